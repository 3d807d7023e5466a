"""Gravity gradient (paper eq. 13) through the simulation: against the closed form for pitched attitudes,
zero with a principal axis at nadir, and the small-angle pitch libration period of a gravity-gradient
stable CubeSat against theory, omega_p = n sqrt(3 (Jx - Jz) / Jy) (x along track, z nadir)."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config, quat_to_dcm, random_inertia  # noqa: E402

from classhil._cffi import load  # noqa: E402
from classhil.core import Simulation  # noqa: E402

ffi, lib = load("_core")
MU = 3.986004418e14


def lvlh_dcm(r, v):
    R = ffi.new("double[3][3]")
    assert lib.chl_lvlh_dcm(list(r), list(v), R) == 0
    return np.array([[R[i][j] for j in range(3)] for i in range(3)])


def dcm_to_quat(R):
    q = ffi.new("double[4]")
    lib.chl_dcm_to_quat(ffi.new("double[3][3]", R.tolist()), q)
    return np.array(list(q))


def rot_y(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def gg_sim(J, **extra):
    cfg = base_config(spacecraft={"inertia_kg_m2": J.tolist() if isinstance(J, np.ndarray) else J}, **extra)
    cfg["torques"]["gravity_gradient"] = True
    return Simulation.from_dict(cfg)


@pytest.mark.parametrize("theta_deg", [-30.0, 5.0, 20.0, 45.0, 80.0])
def test_gg_closed_form_pitched(theta_deg):
    J = [0.042, 0.040, 0.0067]
    sim = gg_sim(J)
    R_ib = lvlh_dcm(sim.r_eci, sim.v_eci) @ rot_y(np.radians(theta_deg))
    sim.set_attitude(dcm_to_quat(R_ib), [0, 0, 0])
    r = np.linalg.norm(sim.r_eci)
    th = np.radians(theta_deg)
    expected = np.array([0.0, -3 * MU / r**3 * (J[0] - J[2]) * np.sin(th) * np.cos(th), 0.0])
    T = sim.torques["gg"]
    print(f"theta {theta_deg}: T_gg = {T}, closed form {expected}")
    assert np.allclose(T, expected, rtol=1e-12, atol=1e-12 * abs(expected[1]) + 1e-30)


def test_gg_zero_with_principal_axis_at_nadir():
    rng = np.random.default_rng(7)
    J = random_inertia(rng)
    w, V = np.linalg.eigh(J)                      # columns of V: principal axes in body
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    sim = gg_sim(J)
    R_il = lvlh_dcm(sim.r_eci, sim.v_eci)
    ref = None
    for k in range(3):                            # each principal axis in turn along LVLH z (nadir)
        perm = np.roll(np.eye(3), k - 2, axis=1)  # maps principal axis k to LVLH z
        R_lb = perm @ V.T
        sim.set_attitude(dcm_to_quat(R_il @ R_lb), [0, 0, 0])
        nadir_b = quat_to_dcm(sim.q_ib).T @ (-sim.r_eci / np.linalg.norm(sim.r_eci))
        assert abs(abs(nadir_b @ V[:, k]) - 1) < 1e-12
        # the size of the torque at 45 deg from that axis, for scale
        ref = 3 * MU / np.linalg.norm(sim.r_eci) ** 3 * (w.max() - w.min()) / 2
        assert np.linalg.norm(sim.torques["gg"]) < 1e-12 * ref


def test_pitch_libration_period():
    J = np.diag([0.042, 0.040, 0.0067])           # 3U: long axis (smallest inertia) at nadir: pitch stable
    sim = gg_sim(J, sim={"dt_s": 0.1, "env_every": 10**9}, orbit={"sgp4_dt_s": 10.0})
    r, v = sim.r_eci, sim.v_eci
    h = np.cross(r, v)
    n = np.linalg.norm(h) / np.linalg.norm(r) ** 2          # orbit rate at the start
    theta0 = np.radians(2.0)
    R_ib = lvlh_dcm(r, v) @ rot_y(theta0)
    w_lvlh_i = h / np.linalg.norm(r) ** 2                   # LVLH angular velocity, ECI
    sim.set_attitude(dcm_to_quat(R_ib), R_ib.T @ w_lvlh_i)
    omega_p = n * np.sqrt(3 * (J[0, 0] - J[2, 2]) / J[1, 1])
    T_theory = 2 * np.pi / omega_p
    ts, th = [], []
    while sim.time < 2.3 * T_theory:
        sim.step(50)
        R_lb = lvlh_dcm(sim.r_eci, sim.v_eci).T @ quat_to_dcm(sim.q_ib)
        ts.append(sim.time)
        th.append(np.arctan2(R_lb[0, 2], R_lb[2, 2]))
    ts, th = np.array(ts), np.array(th)
    # downward zero crossings, linearly interpolated
    idx = np.where((th[:-1] > 0) & (th[1:] <= 0))[0]
    tc = ts[idx] - th[idx] * (ts[idx + 1] - ts[idx]) / (th[idx + 1] - th[idx])
    assert len(tc) >= 2
    T_sim = np.mean(np.diff(tc))
    print(f"pitch libration: simulated period {T_sim / 60:.3f} min, theory {T_theory / 60:.3f} min, "
          f"amplitude {np.degrees(np.max(np.abs(th))):.2f} deg")
    assert T_sim == pytest.approx(T_theory, rel=5e-3)
    assert np.max(np.abs(th)) < np.radians(2.5)             # bounded: gravity-gradient stable
