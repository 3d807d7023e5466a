"""`classhil validate` / `run` on bad input: every error names the key, nothing starts half-way."""
import re
import subprocess
import sys

import pytest

from classhil.cli import main, parse_duration
from classhil.paths import EXAMPLES_DIR

BASE = (EXAMPLES_DIR / "capsat_detumble.toml").read_text()


def _cfg(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _validate(capsys, path):
    rc = main(["validate", str(path)])
    cap = capsys.readouterr()
    return rc, cap.out + cap.err


def test_examples_validate(capsys):
    for name in ("capsat_detumble.toml", "capsat_pointing.toml"):
        rc, out = _validate(capsys, EXAMPLES_DIR / name)
        assert rc == 0 and "ok" in out and "emulator" in out


@pytest.mark.parametrize("old,new,key,why", [
    ("dt_s = 0.05", "dtt_s = 0.05", "sim.dtt_s", "unknown key"),                                  # unknown key
    ("omega_deg_s = [5.9, 4.2, -6.3]", "omega_rpm = [5.9, 4.2, -6.3]", "attitude.omega_rpm", "unknown key"),  # unit
    ("omega_deg_s = [5.9, 4.2, -6.3]", 'omega_deg_s = ["5.9 deg/s", 4.2, -6.3]', "attitude.omega_deg_s", "element 0"),
    ("dt_s = 0.05", "dt_s = -0.05", "sim.dt_s", "-0.05"),                                        # negative step
    ("q = [0.24, 0.189, 0.917, -0.258]", "q = [0.0, 0.0, 0.0, 0.0]", "attitude.q", "non-zero"),    # zero quaternion
    ("size_m = [0.1, 0.1, 0.3405]", "size_m = [0.1, 0.1, 0.3405]\ninertia_kg_m2 = [0.04, -0.01, 0.006]",
     "spacecraft.inertia", ""),                                                                   # not positive definite
    ("2 25544  51.6443 242.7420 0004615 225.0295 296.6842 15.49163961209246",
     "2 25544  51.6443 242.7420 0004615 225.0295 296.6842 15.49163961209247", "orbit.tle_line", "checksum"),  # TLE
    ("duration_min = 190", "duration_min = 190\n[sim]", "c.toml", "TOML"),                        # malformed TOML
    ("max_dipole_am2 = 0.1\n[[coils]]\naxis = \"+y\"", "max_dipole_am2 = 0.1\n[[coils]]\naxis = \"+q\"", "coils[1].axis", "+x"),
    ("mode = \"bdot\"", "mode = \"spin\"", "fsw.mode", "auto"),
    ("mode = \"bdot\"", "mode = \"bdot\"\nt_cycle_s = 4.0", "fsw.t_cycle_s", "shorter"),
    ("mode = \"bdot\"", "mode = \"bdot\"\nt_mag_s = 0.43", "fsw.t_mag_s", "sim.dt_s"),
    ("mode = \"bdot\"", "mode = \"bdot\"\nrate_off_deg_s = 0.1", "fsw.rate_off_deg_s", "hysteresis"),
    ("[sensors.gyro]\nenabled = true", "[sensors.gyro]\nenabled = false", "sensors.gyro.enabled", "emulator"),
    ("gyro_resolution_dps = 0.00875", "gyro_resolution_dps = 0.00875\n[[devices]]\nname = \"fc1\"\nport = \"/dev/ttyUSB0\"\nrole = \"gps\"",
     "devices[0].role", "fc"),
])
def test_bad_config_names_the_key(tmp_path, capsys, old, new, key, why):
    assert old in BASE, old
    rc, out = _validate(capsys, _cfg(tmp_path, BASE.replace(old, new, 1)))
    assert rc == 2, out
    assert key in out and why in out, out
    assert "Traceback" not in out


def test_emulator_needs_six_coils(tmp_path, capsys):
    text = BASE
    i = text.index("[[coils]]")
    text = text[:i] + text[text.index("[[coils]]", i + 1):]           # drop the first coil
    rc, out = _validate(capsys, _cfg(tmp_path, text))
    assert rc == 2 and "coils" in out and "5 [[coils]]" in out


def test_external_fc_needs_a_device(tmp_path, capsys):
    text = BASE.replace('kind = "emulator"', 'kind = "external"\nport = "obc"')
    rc, out = _validate(capsys, _cfg(tmp_path, text))
    assert rc == 2 and "fsw.port" in out and "obc" in out
    ok = text + '\n[[devices]]\nname = "obc"\nport = "/dev/ttyUSB0"\nbaud = 115200\nrole = "fc"\n'
    rc, out = _validate(capsys, _cfg(tmp_path, ok))
    assert rc == 0, out


def test_missing_file(capsys, tmp_path):
    rc, out = _validate(capsys, tmp_path / "nope.toml")
    assert rc == 2 and "nope.toml" in out and "no such file" in out


def test_run_with_bad_config_starts_nothing(tmp_path, capsys):
    cfg = _cfg(tmp_path, BASE.replace("dt_s = 0.05", "dt_s = 0"))
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "-q"]) == 2
    assert "sim.dt_s" in capsys.readouterr().err
    assert not out.exists()


def test_run_refuses_a_foreign_directory(tmp_path, capsys):
    other = tmp_path / "mine"
    other.mkdir()
    (other / "thesis.tex").write_text("keep me")
    assert main(["run", str(EXAMPLES_DIR / "capsat_detumble.toml"), "--out", str(other), "-q"]) == 2
    assert "not a classhil run" in capsys.readouterr().err
    assert (other / "thesis.tex").read_text() == "keep me"


def test_run_with_missing_classrt(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", str(EXAMPLES_DIR / "capsat_detumble.toml"), "--out", str(out), "-q",
               "--classrt", str(tmp_path / "no-classrt")])
    assert rc == 2 and "classrt not found" in capsys.readouterr().err and not out.exists()


def test_bad_target(tmp_path, capsys):
    rc = main(["run", str(EXAMPLES_DIR / "capsat_detumble.toml"), "--out", str(tmp_path / "r"), "--target", "ftp://x"])
    assert rc == 2 and "--target" in capsys.readouterr().err


def test_duration_parsing():
    assert parse_duration("90") == 90.0 and parse_duration("1.5min") == 90.0 and parse_duration("2h") == 7200.0
    for bad in ("-5", "ten", "0s"):
        with pytest.raises(Exception, match="--duration"):
            parse_duration(bad)


def test_entry_point_help():
    r = subprocess.run([sys.executable, "-m", "classhil.cli", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    for cmd in ("validate", "run", "plot", "export", "devices"):
        assert re.search(rf"\b{cmd}\b", r.stdout)


# ---------------------------------------------------------------- serial rates: the same as classrt's
REPO = EXAMPLES_DIR.parent


def _classrt_baud_range():
    """The rates classrt sets (rt_core/rt/crt_serial.h): any whole rate from MIN to MAX."""
    text = (REPO / "rt_core/rt/crt_serial.h").read_text()
    lo = re.search(r"#define CRT_SERIAL_MIN_BAUD (\d+)", text)
    hi = re.search(r"#define CRT_SERIAL_MAX_BAUD (\d+)", text)
    assert lo and hi, "crt_serial.h no longer states its baud range"
    return int(lo.group(1)), int(hi.group(1))


def test_host_serial_rates_match_classrt():
    from classhil.config.host_sections import SERIAL_BAUD_MAX, SERIAL_BAUD_MIN
    assert (SERIAL_BAUD_MIN, SERIAL_BAUD_MAX) == _classrt_baud_range()
    assert SERIAL_BAUD_MIN <= 250000 <= SERIAL_BAUD_MAX


def _device_cfg(tmp_path, role, baud=None):
    text = BASE + f'\n[[devices]]\nname = "link1"\nport = "/dev/ttyUSB0"\nrole = "{role}"\n'
    if role == "helmholtz":   # the cage's 50 ms watchdog needs a setpoint at least every 40 ms (helmholtz_sections)
        text = text.replace("dt_s = 0.05", "dt_s = 0.01", 1)
    if baud is not None:
        text += f"baud = {baud}\n"
    return _cfg(tmp_path, text)


@pytest.mark.parametrize("baud", [300, 1199, 4000001, 250000.5, "250000"])
def test_baud_classrt_refuses_is_refused(tmp_path, capsys, baud):
    rc, out = _validate(capsys, _device_cfg(tmp_path, "sensor_emulator", f'"{baud}"' if isinstance(baud, str) else baud))
    assert rc == 2 and "devices[0].baud" in out and str(baud) in out and "bit/s" in out, out


@pytest.mark.parametrize("baud", [1200, 14400, 250000, 4000000])
def test_baud_classrt_sets_is_accepted(tmp_path, capsys, baud):
    rc, out = _validate(capsys, _device_cfg(tmp_path, "helmholtz", baud))
    assert rc == 0, out


@pytest.mark.parametrize("role,baud", [("sensor_emulator", 250000), ("helmholtz", 250000), ("fc", 115200)])
def test_default_baud_per_role(tmp_path, role, baud):
    from classhil.run.configure import load_run_config
    rc = load_run_config(_device_cfg(tmp_path, role))
    assert f"links.link1.baud = {baud}" in rc.flat and rc.values["devices"][0]["baud"] == baud
    rc = load_run_config(_device_cfg(tmp_path, role, 57600))
    assert "links.link1.baud = 57600" in rc.flat


def _tle_file_cfg(tmp_path, body):
    (tmp_path / "orbit.tle").write_text(body)
    text = re.sub(r'tle_line1 = .*\n', "", BASE)
    text = re.sub(r'tle_line2 = .*\n', 'tle_file = "orbit.tle"\n', text)
    return _cfg(tmp_path, text)


def test_tle_from_a_file(tmp_path, capsys):
    lines = re.findall(r'tle_line\d = "(.*)"', BASE)
    rc, out = _validate(capsys, _tle_file_cfg(tmp_path, "ISS (ZARYA)\n" + "\n".join(lines) + "\n"))
    assert rc == 0, out
    rc, out = _validate(capsys, _tle_file_cfg(tmp_path, lines[0] + "\n" + lines[1].replace("242.7420", "242.74X0")))
    assert rc == 2 and "orbit.tle" in out and "line 2" in out and "column" in out, out
    rc, out = _validate(capsys, _tle_file_cfg(tmp_path, lines[0] + "\n"))
    assert rc == 2 and "orbit.tle" in out, out
    (tmp_path / "orbit.tle").unlink()
    rc, out = _validate(capsys, _cfg(tmp_path, (tmp_path / "c.toml").read_text()))
    assert rc == 2 and "orbit.tle_file" in out and "No such file" in out, out


def test_device_limits_match_classrt(tmp_path, capsys):
    """classrt opens at most CRT_MAX_SERIAL links, each path shorter than its device[] buffer."""
    from classhil.config.host_sections import MAX_DEVICES, MAX_PORT_LEN
    text = (REPO / "rt_core/app/options.h").read_text()
    assert f"#define CRT_MAX_SERIAL {MAX_DEVICES}" in text and f"char device[{MAX_PORT_LEN + 1}];" in text
    rows = "".join(f'\n[[devices]]\nname = "l{i}"\nport = "/dev/ttyUSB{i}"\nrole = "sensor_emulator"\n'
                   for i in range(MAX_DEVICES + 1))
    rc, out = _validate(capsys, _cfg(tmp_path, BASE + rows))
    assert rc == 2 and f"devices[{MAX_DEVICES}]" in out and f"at most {MAX_DEVICES}" in out, out
    long = "/dev/serial/by-id/" + "x" * (MAX_PORT_LEN - 17)
    rc, out = _validate(capsys, _cfg(tmp_path, BASE + f'\n[[devices]]\nname = "a"\nport = "{long}"\nrole = "fc"\n'))
    assert rc == 2 and "devices[0].port" in out and f"at most {MAX_PORT_LEN}" in out, out
    rc, out = _validate(capsys, _cfg(tmp_path, BASE + f'\n[[devices]]\nname = "a"\nport = "{long[:-1]}"\nrole = "fc"\n'))
    assert rc == 0, out
