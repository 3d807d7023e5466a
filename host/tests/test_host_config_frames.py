"""The run configuration's initial attitude and rate in each supported frame, as the simulation receives
them (classhil.config -> rt_core through Simulation.from_dict, the schema `classhil run` uses).

References, independent of the conversion under test: scipy's Rotation for the quaternion and the Euler
angles, the LVLH axes built here from r and v as the paper defines them, and the simulation's own ECEF
position (rt_core's GCRS->ITRS at the start) for the ECEF axes. Tolerances: 1e-12 for pure rotations,
1e-9 (relative) where the ECEF position enters.
"""
import tomllib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from classhil.core import Simulation
from classhil.paths import EXAMPLES_DIR

DEG = np.pi / 180.0


def _R(q):
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()      # scalar first -> scipy's scalar last


def _sim(**attitude):
    d = tomllib.loads((EXAMPLES_DIR / "capsat_detumble.toml").read_text())
    d["attitude"] = attitude
    return Simulation.from_dict(d, base_dir=EXAMPLES_DIR)


def _lvlh(r, v):
    z = -r / np.linalg.norm(r)
    y = -np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    return np.column_stack([np.cross(y, z), y, z])                       # columns: LVLH x, y, z in ECI


def test_quaternion_in_eci_is_q_ib():
    q = np.array([0.24, 0.189, 0.917, -0.258])
    s = _sim(q=list(q), frame="eci")
    assert np.allclose(s.q_ib, q / np.linalg.norm(q), atol=1e-12)


def test_quaternion_and_euler_relative_to_lvlh():
    q_lb = np.array([0.427, 0.468, 0.137, 0.762])
    s = _sim(q=list(q_lb), frame="lvlh")
    R_il = _lvlh(np.array(s.r_eci), np.array(s.v_eci))
    assert np.allclose(_R(s.q_ib), R_il @ _R(q_lb / np.linalg.norm(q_lb)), atol=1e-12)
    s = _sim(euler_deg=[30.0, -20.0, 75.0], euler_seq="321", frame="lvlh")
    R_lb = Rotation.from_euler("ZYX", [30.0, -20.0, 75.0], degrees=True).as_matrix()   # intrinsic 3-2-1
    assert np.allclose(_R(s.q_ib), R_il @ R_lb, atol=1e-12)


def test_quaternion_relative_to_ecef():
    # body axes = ECEF axes at the start: the ECI position seen in body axes is the ECEF position
    s = _sim(q=[1.0, 0.0, 0.0, 0.0], frame="ecef")
    r_b = _R(s.q_ib).T @ np.array(s.r_eci)
    assert np.allclose(r_b, s.r_ecef, rtol=1e-9, atol=1e-3)
    s = _sim(euler_deg=[10.0, 20.0, 30.0], euler_seq="313", frame="ecef")
    R_eb = Rotation.from_euler("ZXZ", [10.0, 20.0, 30.0], degrees=True).as_matrix()
    # R_ib = R_ie R_eb, so R_ib^T r_eci = R_eb^T r_ecef
    assert np.allclose(_R(s.q_ib).T @ np.array(s.r_eci), R_eb.T @ np.array(s.r_ecef), rtol=1e-9, atol=1e-3)


@pytest.mark.parametrize("frame", ["body", "eci", "lvlh", "ecef"])
def test_rate_in_each_frames_axes(frame):
    w = np.array([5.9, 4.2, -6.3])
    q = [0.24, 0.189, 0.917, -0.258]
    s = _sim(q=q, frame="eci", omega_deg_s=list(w), omega_frame=frame)
    R_ib = _R(np.array(q) / np.linalg.norm(q))
    if frame == "body":
        want = w * DEG
    elif frame == "eci":
        want = R_ib.T @ (w * DEG)
    elif frame == "lvlh":
        want = R_ib.T @ _lvlh(np.array(s.r_eci), np.array(s.v_eci)) @ (w * DEG)
    else:
        # the ECEF axes in body axes, from the ECEF and ECI positions of a body fixed to ECEF
        e = _sim(q=[1.0, 0.0, 0.0, 0.0], frame="ecef", omega_deg_s=list(w), omega_frame="ecef")
        assert np.allclose(e.omega_b, w * DEG, rtol=1e-9)
        return
    assert np.allclose(s.omega_b, want, rtol=1e-12, atol=1e-15)
    assert np.linalg.norm(s.omega_b) == pytest.approx(np.linalg.norm(w) * DEG, rel=1e-12)
