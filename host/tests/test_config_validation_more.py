"""Validation gaps an audit found: each configuration here passed `classhil validate` and then failed (or
misbehaved) in the run. Every error must name the key (or option) the user wrote and say what is allowed.

References: python-sgp4 (Vallado's code, an independent SGP4) for the decay time; ERFA through rt_core for
the calendar; a pseudo-terminal that echoes for the looped-back serial port.
"""
import math
import os
import threading

import numpy as np
import pytest

from classhil import config
from classhil.cli import main
from classhil.config import ConfigError
from classhil.devices import ECHO, list_devices, probe
from classhil.run.configure import load_run_config

L1 = "1 25544U 98067A   20045.18587073  .00000950  00000-0  25302-4 0  9990"
L2 = "2 25544  51.6443 242.7420 0004615 225.0295 296.6842 15.49163961209246"
# the audit's tle_ecc.toml: line 2 with e = 0.9994615 (valid checksum), perigee far inside the Earth
L2_ECC = "2 25544  51.6443 242.7420 9994615 225.0295 296.6842 15.49163961209243"
# a low orbit (16.0 rev/day, ~270 km) with a large drag term (B* = 0.05): SGP4 reports decay after ~12 h
L1_DRAG = "1 25544U 98067A   20045.18587073  .00000950  00000-0  50000-1 0  9990"
L2_LOW = "2 25544  51.6443 242.7420 0004615 225.0295 296.6842 16.00000000209248"

COILS = "".join(f'[[coils]]\naxis = "{a}"\nmax_dipole_am2 = 0.1\n' for a in ("+x", "+y", "+z") * 2)

# the audit's configurations (from examples/capsat_detumble.toml), with {sim}, {orbit} and {extra} to vary
BASE = """
[sim]
dt_s = 0.05
{sim}

[orbit]
{orbit}

[environment]
igrf_model = 14
atmosphere = "harris_priester"

[spacecraft]
mass_kg = 4.0
size_m = [0.1, 0.1, 0.3405]

[attitude]
q = [0.24, 0.189, 0.917, -0.258]
omega_deg_s = [5.9, 4.2, -6.3]

""" + COILS + """
[sensors.mag]
enabled = true
lsb_nt = 14.6
noise_std_nt = [50.0, 50.0, 50.0]
odr_hz = 5.0

[sensors.gyro]
enabled = true
lsb_dps = 0.00875
noise_std_dps = [0.01, 0.01, 0.01]
odr_hz = 5.0

[fsw]
kind = "emulator"
mode = "bdot"
bdot_source = "gyro"

{extra}
"""


def write(tmp_path, sim="duration_min = 190", l1=L1, l2=L2, extra="", name="run.toml"):
    p = tmp_path / name
    p.write_text(BASE.format(sim=sim, orbit=f'tle_line1 = "{l1}"\ntle_line2 = "{l2}"', extra=extra))
    return p


def refused(path, duration_s=None):
    with pytest.raises(ConfigError) as e:
        load_run_config(path, duration_s)
    return e.value


# ----------------------------------------------------------------------------- 1. whole steps

def test_duration_not_a_whole_number_of_steps_is_refused_with_the_nearest_valid_ones(tmp_path, capsys):
    e = refused(write(tmp_path, "duration_s = 10.03"))
    assert e.key == "sim.duration_s"
    assert "whole number of sim.dt_s = 0.05 s steps" in str(e) and "10 s and 10.05 s" in str(e)
    # the same through the command: exit 2, one line naming the key
    assert main(["validate", str(write(tmp_path, "duration_s = 10.03"))]) == 2
    assert "sim.duration_s: 10.03 s is not a whole number" in capsys.readouterr().err
    # in minutes: named as given, the nearest valid ones in minutes (10.0005 min = 600.03 s)
    e = refused(write(tmp_path, "duration_min = 10.0005"))
    assert e.key == "sim.duration_min" and "10 min and 10.00083333 min" in str(e)
    e = refused(write(tmp_path, "duration_s = 0.01"))
    assert e.key == "sim.duration_s" and "shorter than one step" in str(e) and "0.05 s" in str(e)
    # whole numbers of steps pass, including ones that are not exact in binary (190 min / 0.05 s)
    for ok in ("duration_s = 10.05", "duration_min = 190", "duration_s = 0.05", "duration_min = 0.35"):
        rc = load_run_config(write(tmp_path, ok))
        assert rc.duration_s / rc.dt_s == pytest.approx(round(rc.duration_s / rc.dt_s), abs=1e-9)
    # the same check for the shared schema (Simulation.from_dict goes through config.to_flat)
    doc = {"sim": {"dt_s": 0.005, "duration_s": 1.0025}, "orbit": {"tle_line1": L1, "tle_line2": L2}}
    with pytest.raises(ConfigError, match=r"sim.duration_s: 1.0025 s .* 1 s and 1.005 s"):
        config.to_flat(doc)
    # no run length given: the default 300 min becomes the nearest whole number of steps (no error about a
    # key nobody wrote)
    doc = {"sim": {"dt_s": 0.041}, "orbit": {"tle_line1": L1, "tle_line2": L2}}
    dur = [float(ln.split(" = ")[1]) for ln in config.to_flat(doc).splitlines() if ln.startswith("sim.duration_s")][0]
    assert dur == pytest.approx(round(18000 / 0.041) * 0.041, abs=1e-9) and abs(dur - 18000) <= 0.0205


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan, 1e12, 1e9 + 1, -1.0, 0.0])
def test_duration_option_out_of_range_is_refused_naming_it(tmp_path, bad):
    e = refused(write(tmp_path), bad)
    assert e.key == "--duration" and "at most 1e+09 s" in str(e) and "> 0" in str(e)


def test_duration_option_must_be_whole_steps_and_replaces_the_files(tmp_path):
    p = write(tmp_path)
    e = refused(p, 10.03)
    assert e.key == "--duration" and "10 s and 10.05 s" in str(e)
    for tiny in (0.01, 1e-9, 1e-3):
        e = refused(p, tiny)
        assert e.key == "--duration" and "shorter than one step" in str(e)
    rc = load_run_config(p, 3.0)
    assert rc.duration_s == 3.0
    assert [ln for ln in rc.flat.splitlines() if ln.startswith("sim.duration_s")] == ["sim.duration_s = 3.0"]


# ----------------------------------------------------------------------------- 3. the key given

def test_zero_duration_names_the_key_given(tmp_path):
    e = refused(write(tmp_path, "duration_min = 0"))
    assert e.key == "sim.duration_min" and "> 0" in str(e)
    e = refused(write(tmp_path, "duration_s = 0"))
    assert e.key == "sim.duration_s"


# ----------------------------------------------------------------------------- 2. the orbit

def test_perigee_inside_the_earth_is_refused(tmp_path):
    e = refused(write(tmp_path, l2=L2_ECC))
    assert e.key == "orbit.tle_line2" and "perigee" in str(e)
    # a(1 - e) - R: from the mean motion by Kepler's third law (WGS-72 mu, the TLE's constants)
    n = 15.49163961 * 2 * math.pi / 86400.0
    a_km = (398600.8 / n ** 2) ** (1 / 3)
    h_km = float(str(e).split("perigee altitude ")[1].split(" km")[0])
    assert h_km == pytest.approx(a_km * (1 - 0.9994615) - 6378.135, abs=15.0)   # SGP4's a is Brouwer's
    assert h_km < -6000
    # from a file: named by the file and its line
    (tmp_path / "bad.tle").write_text(f"ISS\n{L1}\n{L2_ECC}\n")
    p = tmp_path / "f.toml"
    p.write_text(write(tmp_path).read_text().replace(f'tle_line1 = "{L1}"\ntle_line2 = "{L2}"', 'tle_file = "bad.tle"'))
    e = refused(p)
    assert e.key == "orbit.tle_file" and "line 3" in str(e) and "perigee" in str(e)


def _sgp4_first_error_min(l1, l2, t_min):
    """First time (min from epoch) on the grid at which python-sgp4 (Vallado's code) reports an error."""
    from sgp4.api import WGS72, Satrec
    sat = Satrec.twoline2rv(l1, l2, WGS72)
    for t in t_min:
        err, _, _ = sat.sgp4_tsince(float(t))
        if err:
            return t, err
    return None, 0


def test_a_run_during_which_the_orbit_decays_is_refused_naming_the_time(tmp_path):
    t_err, code = _sgp4_first_error_min(L1_DRAG, L2_LOW, np.arange(0.0, 800.0, 10.0))
    assert code == 6 and t_err == 740.0                     # the independent SGP4 agrees on the grid point
    e = refused(write(tmp_path, "duration_min = 800", l1=L1_DRAG, l2=L2_LOW))
    assert e.key == "orbit"
    assert str(e) == "orbit: SGP4 error 6 (decayed) at t = 740.0 min; shorten the run or use a newer TLE"
    # shorter: fine; --duration is checked over its own length
    p = write(tmp_path, "duration_min = 700", l1=L1_DRAG, l2=L2_LOW)
    load_run_config(p)
    e = refused(p, 800 * 60.0)
    assert "SGP4 error 6 (decayed) at t = 740.0 min" in str(e)
    # t is counted from the run's start (here 600 min after the TLE epoch)
    start = "start_utc = \"2020-02-14T14:27:39.9Z\"\nduration_min = 200"     # epoch 04:27:39.9 + 600 min
    e = refused(write(tmp_path, start, l1=L1_DRAG, l2=L2_LOW))
    assert "SGP4 error 6 (decayed) at t = 140.0 min" in str(e)
    # already decayed when the run starts (a year after the epoch)
    e = refused(write(tmp_path, 'start_utc = "2021-02-14T00:00:00Z"\nduration_min = 10', l1=L1_DRAG, l2=L2_LOW))
    assert e.key == "orbit" and "SGP4 failed at the start" in str(e) and "365.8 days after the TLE epoch" in str(e)


# ----------------------------------------------------------------------------- 7. start time

def test_invalid_start_time_says_the_format(tmp_path):
    for bad, why in (("2020-02-30T00:00:00Z", "day 30"), ("2020-13-01T00:00:00Z", "month 13"),
                     ("14/02/2020 04:27", "got '14/02/2020 04:27'")):
        e = refused(write(tmp_path, f'start_utc = "{bad}"\nduration_min = 10'))
        assert e.key == "sim.start_utc" and why in str(e)
        assert "2020-02-14T04:27:39Z" in str(e) and "2020-02-14 04:27:39" in str(e) and "UTC" in str(e)
    load_run_config(write(tmp_path, 'start_utc = "2020-02-14 04:27:39"\nduration_min = 10'))


# ----------------------------------------------------------------------------- 4. devices

def test_two_devices_on_one_port_are_refused(tmp_path):
    dev = ('[[devices]]\nname = "mag"\nport = "{a}"\nrole = "sensor_emulator"\n'
           '[[devices]]\nname = "gyro"\nport = "{b}"\nrole = "sensor_emulator"\n')
    e = refused(write(tmp_path, extra=dev.format(a="/dev/ttyUSB0", b="/dev/ttyUSB0")))
    assert e.key == "devices[1].port" and "devices[0]" in str(e) and "'mag'" in str(e)
    # the same device through a symbolic link (as /dev/serial/by-id/... are)
    real = tmp_path / "ttyACM7"
    real.write_text("")
    os.symlink(real, tmp_path / "by-id-arduino")
    e = refused(write(tmp_path, extra=dev.format(a=real, b=tmp_path / "by-id-arduino")))
    assert e.key == "devices[1].port" and "same device" in str(e)
    load_run_config(write(tmp_path, extra=dev.format(a="/dev/ttyUSB0", b="/dev/ttyUSB1")))


# ----------------------------------------------------------------------------- 5. --timeout

@pytest.mark.parametrize("bad", ["-1", "0", "inf", "nan"])
def test_devices_refuses_a_timeout_that_is_not_positive_and_finite(bad, capsys):
    assert main(["devices", "--port", "/dev/null", "--timeout", bad]) == 2
    err = capsys.readouterr().err
    assert "--timeout" in err and "> 0" in err and "no answer" not in err
    with pytest.raises(ValueError, match="timeout_s"):
        probe("/dev/null", timeout_s=float(bad))


# ----------------------------------------------------------------------------- 6. an echoing port

class EchoPort:
    """A pseudo-terminal whose far end sends back every byte it receives (a USB-serial adapter with TX
    wired to RX)."""

    def __init__(self):
        self.master, self._slave = os.openpty()
        self.path = os.ttyname(self._slave)
        threading.Thread(target=self._run, daemon=True).start()

    def _run(self):
        while True:
            try:
                d = os.read(self.master, 512)
                os.write(self.master, d)
            except OSError:
                return

    def close(self):
        os.close(self._slave)
        os.close(self.master)


def test_a_port_that_echoes_is_not_a_classhil_device(capsys):
    port = EchoPort()
    try:
        r = probe(port.path, timeout_s=1.5)
        assert r["ok"] is False and r["answer"] == ECHO and "role" not in r
        assert "TX looped to RX" in r["answer"]
        [row] = list_devices([port.path], timeout_s=1.5)
        assert row["answer"] == ECHO
        assert main(["devices", "--port", port.path, "--timeout", "1.5"]) == 1
        assert "echoes what is sent" in capsys.readouterr().out
    finally:
        port.close()
