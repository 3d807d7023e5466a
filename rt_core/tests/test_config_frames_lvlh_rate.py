"""attitude.omega_relative_to = "lvlh" (the paper's omega_b/r) and TLE-file errors naming orbit.tle_file.

References, independent of the conversion under test: the LVLH axes and their rate built here with numpy from
the simulation's own r, v (the paper's definition: x along v, y = -(r x v)/|r x v|, z = -r/|r|; the frame turns
at (r x v)/|r|^2), and the ISS TLE's mean motion (15.4916 rev/day = 0.06454 deg/s).
"""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import ISS_L1, ISS_L2, base_config, quat_to_dcm  # noqa: E402

from classhil import config  # noqa: E402
from classhil.config import ConfigError  # noqa: E402
from classhil.core import Simulation  # noqa: E402

DEG = np.pi / 180.0


def _lvlh(r, v):
    z = -r / np.linalg.norm(r)
    y = -np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    return np.column_stack([np.cross(y, z), y, z])


def test_lvlh_aligned_zero_relative_rate_is_the_orbit_rate_and_stays_aligned():
    s = Simulation.from_dict(base_config(sim={"dt_s": 0.05}, attitude={
        "q": [1, 0, 0, 0], "frame": "lvlh", "omega_deg_s": [0, 0, 0], "omega_relative_to": "lvlh"}))
    r, v = np.array(s.r_eci), np.array(s.v_eci)
    w_orb = np.linalg.norm(np.cross(r, v)) / (r @ r)
    # about -y_LVLH, i.e. body -y (body = LVLH axes), to 1e-12 relative
    assert np.allclose(s.omega_b, [0.0, -w_orb, 0.0], rtol=0, atol=1e-12 * w_orb)
    assert abs(np.linalg.norm(s.omega_b) / DEG - 0.06454) < 0.0005      # deg/s; ISS mean motion
    # torque-free (gravity gradient off): the body keeps turning with LVLH; 10 min of the ISS orbit
    worst = 0.0
    for _ in range(20):
        s.step(600)                                                     # 30 s
        R_il = _lvlh(np.array(s.r_eci), np.array(s.v_eci))
        R_lb = R_il.T @ quat_to_dcm(np.array(s.q_ib))
        worst = max(worst, np.arccos(np.clip((np.trace(R_lb) - 1) / 2, -1, 1)))
    # the LVLH rate varies with the eccentricity (e = 0.00046: 2e relative) while the body rate is constant:
    # over 600 s that is <= 2 e w t = 6.1e-4 rad; measured 2.2e-4 rad (without the orbit rate: 0.66 rad)
    print(f"LVLH alignment error over 600 s: {worst:.3e} rad")
    assert worst < 4e-4, worst


def test_relative_rate_in_lvlh_axes_adds_to_the_orbit_rate():
    q_lb = np.array([0.427, 0.468, 0.137, 0.762])
    q_lb /= np.linalg.norm(q_lb)
    w_rel = np.array([0.3, -0.2, 0.5])        # deg/s, in LVLH axes, relative to LVLH
    s = Simulation.from_dict(base_config(attitude={"q": list(q_lb), "frame": "lvlh", "omega_deg_s": list(w_rel),
                                                   "omega_frame": "lvlh", "omega_relative_to": "lvlh"}))
    r, v = np.array(s.r_eci), np.array(s.v_eci)
    R_il = _lvlh(r, v)
    R_ib = R_il @ quat_to_dcm(q_lb)
    want = R_ib.T @ (R_il @ (w_rel * DEG) + np.cross(r, v) / (r @ r))
    assert np.allclose(s.omega_b, want, rtol=0, atol=1e-14)
    # the default stays the inertial rate (today's behaviour)
    s0 = Simulation.from_dict(base_config(attitude={"q": list(q_lb), "frame": "lvlh", "omega_deg_s": list(w_rel),
                                                    "omega_frame": "lvlh"}))
    assert np.allclose(s0.omega_b, R_ib.T @ R_il @ (w_rel * DEG), rtol=0, atol=1e-14)


def test_omega_relative_to_bad_value_names_the_key():
    with pytest.raises(ConfigError, match=r"^attitude\.omega_relative_to: got 'body' .*'inertial', 'lvlh'"):
        config.to_flat(base_config(attitude={"omega_relative_to": "body"}))


def _file_cfg(tmp_path, body):
    (tmp_path / "iss.tle").write_text(body)
    return {"orbit": {"tle_file": "iss.tle"}}


def test_tle_file_errors_name_the_file_key_and_its_line(tmp_path):
    good = config.to_flat(_file_cfg(tmp_path, "ISS (ZARYA)\n" + ISS_L1 + "\n" + ISS_L2 + "\n"), base_dir=tmp_path)
    assert ISS_L2 in good
    bad2 = ISS_L2.replace("51.6443", "51.6444")                           # checksum error on line 2
    with pytest.raises(ConfigError) as e:
        config.to_flat(_file_cfg(tmp_path, "ISS (ZARYA)\n\n" + ISS_L1 + "\n" + bad2 + "\n"), base_dir=tmp_path)
    assert e.value.key == "orbit.tle_file"
    assert "iss.tle' line 4: line 2, column 69 (checksum)" in str(e.value), str(e.value)
    bad1 = ISS_L1.replace("20045.18587073", "20045.18587074")            # checksum error on line 1
    with pytest.raises(ConfigError) as e:
        config.to_flat(_file_cfg(tmp_path, bad1 + "\n" + ISS_L2 + "\n"), base_dir=tmp_path)
    assert e.value.key == "orbit.tle_file" and "' line 1: line 1" in str(e.value), str(e.value)
    (tmp_path / "bin.tle").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigError, match=r"^orbit\.tle_file: .*not a text file"):
        config.to_flat({"orbit": {"tle_file": "bin.tle"}}, base_dir=tmp_path)
    # inline lines still name the inline key of the failing line
    with pytest.raises(ConfigError, match=r"^orbit\.tle_line2: line 2"):
        config.to_flat({"orbit": {"tle_line1": ISS_L1, "tle_line2": bad2}})


def _checksum(line):
    s = sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68])
    return line[:68] + str(s % 10)


def test_orbit_failure_at_the_start_names_the_file(tmp_path):
    # B* = 1 (absurd drag): SGP4 has decayed by a start date a year after the epoch
    l1 = _checksum(ISS_L1.replace(" 25302-4", " 99999-0"))
    doc = _file_cfg(tmp_path, "ISS\n" + l1 + "\n" + ISS_L2 + "\n")
    doc["sim"] = {"start_utc": "2021-01-01T00:00:00Z"}
    doc["attitude"] = {"frame": "lvlh"}                  # needs the start state
    with pytest.raises(ConfigError) as e:
        config.to_flat(doc, base_dir=tmp_path)
    assert e.value.key == "orbit.tle_file" and "iss.tle' lines 2-3: SGP4 failed at the start" in str(e.value)
