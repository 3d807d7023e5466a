"""`classhil devices` against pseudo-terminals playing devices: a classhil sensor emulator, one built
from another spec, one that answers garbage, a silent one, and a port that does not exist."""
import array
import fcntl
import os
import threading

import pytest

from classhil import protocol as P
from classhil.cli import main
from classhil.devices import probe
from classhil.paths import EXAMPLES_DIR


TCGETS2 = 0x802C542A  # Linux: struct termios2 (c_ispeed, c_ospeed are ints 9 and 10)


def line_speed(fd):
    """The baud rate the port's owner set (read through the pseudo-terminal's termios2)."""
    buf = array.array("i", [0] * 11)
    fcntl.ioctl(fd, TCGETS2, buf)
    return buf[10]


class FakeDevice:
    """behaviour 'ok', 'other_spec', 'garbage', 'silent'; with baud, a device whose line runs at that
    rate: opened at another rate it receives noise and sends noise, as a real UART would."""

    def __init__(self, behaviour, baud=None):
        self.baud = baud
        self.master, slave = os.openpty()
        self.path = os.ttyname(slave)
        self._slave = slave
        self.behaviour = behaviour
        self._stop = False
        self.t = threading.Thread(target=self._run, daemon=True)
        self.t.start()

    def _run(self):
        dec = P.FrameDecoder()
        while not self._stop:
            try:
                data = os.read(self.master, 256)
            except OSError:
                return
            if self.baud is not None and line_speed(self.master) != self.baud:
                os.write(self.master, bytes([0xF0, 0x0F, 0xFF, 0x80]) * 4)
                continue
            for m in dec.feed(data):
                if type(m).__name__ != "HELLO":
                    continue
                if self.behaviour == "ok":
                    os.write(self.master, P.encode_frame(P.HELLO(protocol_version=P.PROTOCOL_VERSION, role=3,
                                                                 node_name="arduino_mag", spec_digest=P.SPEC_DIGEST)))
                elif self.behaviour == "other_spec":
                    os.write(self.master, P.encode_frame(P.HELLO(protocol_version=P.PROTOCOL_VERSION, role=4,
                                                                 node_name="helmholtz", spec_digest=0x12345678)))
            if self.behaviour == "garbage" and data:
                os.write(self.master, b"Hello from a GPS\r\n$GPGGA,,,,\r\n")

    def close(self):
        self._stop = True
        os.close(self._slave)
        os.close(self.master)


@pytest.fixture
def device(request):
    d = FakeDevice(*request.param) if isinstance(request.param, tuple) else FakeDevice(request.param)
    yield d
    d.close()


@pytest.mark.parametrize("device", ["ok"], indirect=True)
def test_classhil_device_answers(device, capsys):
    r = probe(device.path, timeout_s=2.0)
    assert r["ok"] and r["role"] == "sensor_emulator" and r["name"] == "arduino_mag"
    assert main(["devices", "--port", device.path, "--timeout", "2"]) == 0
    assert "sensor_emulator 'arduino_mag'" in capsys.readouterr().out


@pytest.mark.parametrize("device", [("ok", 250000)], indirect=True)
def test_devices_probes_at_250000_baud_by_default(device, capsys):
    assert main(["devices", "--port", device.path, "--timeout", "1.5"]) == 0
    assert "sensor_emulator 'arduino_mag'" in capsys.readouterr().out
    assert main(["devices", "--port", device.path, "--baud", "115200", "--timeout", "1"]) == 1
    assert "not with a classhil HELLO" in capsys.readouterr().out


@pytest.mark.parametrize("device", [("ok", 115200)], indirect=True)
def test_devices_tries_a_list_of_rates(device, capsys):
    assert main(["devices", "--port", device.path, "--timeout", "1"]) == 1
    assert "at 250000 baud" in capsys.readouterr().out
    assert main(["devices", "--port", device.path, "--baud", "250000,115200", "--timeout", "1"]) == 0
    out = capsys.readouterr().out
    assert "sensor_emulator 'arduino_mag'" in out and "at 115200 baud" in out


def test_devices_refuses_a_bad_rate_list():
    with pytest.raises(SystemExit):
        main(["devices", "--baud", "fast"])


@pytest.mark.parametrize("device", ["other_spec"], indirect=True)
def test_device_of_another_spec(device):
    r = probe(device.path, timeout_s=2.0)
    assert not r["ok"] and "another protocol spec" in r["answer"] and "helmholtz" in r["answer"]


@pytest.mark.parametrize("device", ["garbage"], indirect=True)
def test_device_answering_wrongly(device, capsys):
    assert main(["devices", "--port", device.path, "--timeout", "1"]) == 1
    out = capsys.readouterr().out
    assert device.path in out and "not with a classhil HELLO" in out and "baud" in out


@pytest.mark.parametrize("device", ["silent"], indirect=True)
def test_silent_device(device):
    r = probe(device.path, timeout_s=0.6)
    assert not r["ok"] and r["answer"] == "no answer within 0.6 s"


def test_missing_port(capsys):
    assert main(["devices", "--port", "/dev/ttyclasshil-none", "--timeout", "0.2"]) == 1
    out = capsys.readouterr().out
    assert "/dev/ttyclasshil-none" in out and "cannot open" in out and "No such file" in out


BASE = (EXAMPLES_DIR / "capsat_detumble.toml").read_text()


def _external(tmp_path, port, role="fc"):
    text = BASE.replace('kind = "emulator"', 'kind = "external"\nport = "obc"')
    text += f'\n[[devices]]\nname = "obc"\nport = "{port}"\nrole = "{role}"\n'
    p = tmp_path / "ext.toml"
    p.write_text(text)
    return p


def test_run_with_a_missing_port_starts_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(_external(tmp_path, "/dev/ttyclasshil-none")), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "devices[0].port" in err and "/dev/ttyclasshil-none" in err and not out.exists()


@pytest.mark.parametrize("device", ["garbage"], indirect=True)
def test_run_with_a_device_answering_wrongly_starts_nothing(device, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(_external(tmp_path, device.path)), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "devices[0].port" in err and "not with a classhil HELLO" in err and not out.exists()


@pytest.mark.parametrize("device", ["ok"], indirect=True)
def test_run_with_a_device_of_the_wrong_role_starts_nothing(device, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(_external(tmp_path, device.path, role="fc")), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "answers as sensor_emulator 'arduino_mag'" in err and "role is fc" in err and not out.exists()


def _with_sensor_board(tmp_path):
    """The detumble example (built-in emulator) with its magnetometer emulated by an Arduino."""
    text = BASE.replace("[sensors.mag]\nenabled = true\n", '[sensors.mag]\nenabled = true\nsource = "magboard"\n')
    assert 'source = "magboard"' in text
    text += '\n[[devices]]\nname = "magboard"\nport = "/dev/ttyclasshil-none"\nrole = "sensor_emulator"\n'
    p = tmp_path / "board.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("make", [_external, _with_sensor_board])
def test_hardware_on_a_link_refuses_lockstep_before_anything_starts(make, tmp_path, capsys):
    """Hardware runs on its own clock: --lockstep (which would race ahead of it) is refused, naming what is
    in the loop and what to do; without a mode flag such a run is real time (it gets as far as the port)."""
    cfg = make(tmp_path, "/dev/ttyclasshil-none") if make is _external else make(tmp_path)
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--lockstep", "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "lockstep cannot pace it" in err and "--realtime" in err and not out.exists()
    assert ('fsw.kind = "external"' in err) if make is _external else ('devices[0] ("magboard", sensor_emulator)' in err)
    assert main(["run", str(cfg), "--out", str(out), "-q"]) == 2          # default: real time, probes the port
    err = capsys.readouterr().err
    assert "devices[0].port" in err and "/dev/ttyclasshil-none" in err and not out.exists()
