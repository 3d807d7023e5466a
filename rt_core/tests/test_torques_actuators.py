"""Actuators through the simulation: magnetorquers (eq. 30, T = m x B) with dipole saturation and per-coil
on/off (CAPSat's six coils +X,+Y,+Z,-X,-Y,-Z), and reaction wheels (gyrostat: total H conserved while the
motor exchanges momentum; torque limit; no torque past the speed limit; viscous and Coulomb friction)."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config, quat_to_dcm  # noqa: E402

from classhil.core import Simulation  # noqa: E402

CAPSAT = [{"axis": a, "max_dipole_am2": 0.2} for a in ("+x", "+y", "+z", "-x", "-y", "-z")]


def test_magnetorquers_saturation_on_off_and_m_cross_b():
    sim = Simulation.from_dict(base_config(coils=CAPSAT, attitude={"q": [0.9, 0.1, -0.3, 0.2]}))
    sim.set_coil(0, 0.15, on=True)          # +X, within the limit
    sim.set_coil(1, 0.5, on=True)           # +Y, saturates at 0.2
    sim.set_coil(2, -0.7, on=True)          # +Z, saturates at -0.2
    sim.set_coil(3, 0.1, on=False)          # -X, off: no dipole
    assert np.allclose(sim.m_cmd, [0.15, 0.2, -0.2], atol=1e-15)
    sim.step(1)
    # the torque of the step is m x B at its start; B_b changes only slightly over one 5 ms step
    sim.set_attitude(sim.q_ib, sim.omega_b)  # torques at the current state
    assert np.allclose(sim.torques["mtq"], np.cross([0.15, 0.2, -0.2], sim.b_body), rtol=1e-12, atol=1e-22)
    sim.set_coil(3, 0.1, on=True)            # -X on now cancels part of +X
    assert np.allclose(sim.m_cmd, [0.05, 0.2, -0.2], atol=1e-15)
    for i in range(6):
        sim.set_coil(i, 0.0, on=False)
    sim.set_attitude(sim.q_ib, sim.omega_b)
    assert np.all(sim.torques["mtq"] == 0)
    with pytest.raises(ValueError, match="no coil 6"):
        sim.set_coil(6, 0.1)


WHEEL = {"axis": [0, 0, 1], "inertia_kg_m2": 2e-5, "max_torque_nm": 1e-3, "max_speed_rpm": 3000.0}


def wheel_sim(**wheel):
    cfg = base_config(sim={"env_every": 10**9}, wheels=[{**WHEEL, **wheel}],
                      spacecraft={"inertia_kg_m2": [0.03, 0.03, 0.01]})
    return Simulation.from_dict(cfg)


def test_wheel_exchanges_momentum_and_respects_limits():
    sim = wheel_sim()
    H0 = sim.h_inertial
    sim.set_wheel(0, 5e-3)                   # clamped to 1e-3 N m
    sim.step(200)                            # 1 s
    Js = 0.01 - 2e-5
    assert sim.wheel_speeds[0] == pytest.approx(1e-3 * 1.0 * (1 / 2e-5 + 1 / Js), rel=1e-9)  # relative speed
    assert sim.omega_b[2] == pytest.approx(-1e-3 * 1.0 / Js, rel=1e-9)                       # body reacts
    assert np.allclose(sim.h_inertial, H0, atol=1e-15)                                       # total H kept
    assert np.allclose(sim.torques["wheels"], [0, 0, -1e-3], rtol=1e-12)
    # speed limit: keep commanding, the wheel stops accelerating at 3000 rpm
    wmax = 3000 * 2 * np.pi / 60
    sim.step(200 * 10)
    assert sim.wheel_speeds[0] <= wmax + 1e-3 * 0.005 * (1 / 2e-5 + 1 / Js) + 1e-9
    assert sim.wheel_speeds[0] > wmax - 1e-6
    assert np.allclose(sim.torques["wheels"], 0, atol=1e-18)
    assert np.allclose(sim.h_inertial, H0, atol=1e-14)


def test_wheel_friction():
    visc, coul = 2e-7, 1e-6
    sim = wheel_sim(viscous_nm_s=visc, coulomb_nm=coul, speed0_rpm=2000.0)
    w0 = sim.wheel_speeds[0]
    H0 = sim.h_inertial
    sim.step(200 * 20)                       # 20 s, no motor torque: friction only
    # d(speed)/dt = -(visc speed + coul) (1/J_w + 1/J_s): exponential approach to -coul/visc
    k = (1 / 2e-5 + 1 / (0.01 - 2e-5))
    tau = 1 / (visc * k)
    w_inf = -coul / visc
    expected = w_inf + (w0 - w_inf) * np.exp(-20.0 / tau)
    assert sim.wheel_speeds[0] == pytest.approx(expected, rel=1e-8)
    assert np.allclose(sim.h_inertial, H0, atol=1e-15)   # friction is internal: total H kept


def test_external_torque_in_each_frame_and_residual_dipole():
    """The external torque setter in body, ECI and LVLH axes, against R(q)^T and an LVLH triad written out
    here (x along v, y = -(r x v)/|r x v|, z = -r/|r|, as the paper); and the residual dipole m x B_b."""
    sim = Simulation.from_dict(base_config(attitude={"q": [0.9, 0.1, -0.3, 0.2], "omega_deg_s": [1, -2, 3]},
                                           torques={"residual_dipole": True},
                                           spacecraft={"residual_dipole_am2": [0.01, -0.02, 0.005]}))
    sim.step(10)
    T = np.array([1e-5, -2e-5, 3e-5])
    for frame in ("body", "eci", "lvlh"):
        sim.set_external_torque(T, frame=frame)
        sim.set_attitude(sim.q_ib, sim.omega_b)            # re-evaluates the torque fields at this state
        r, v = sim.r_eci, sim.v_eci
        z = -r / np.linalg.norm(r)
        y = -np.cross(r, v) / np.linalg.norm(np.cross(r, v))
        R_il = np.column_stack((np.cross(y, z), y, z))
        T_i = {"body": quat_to_dcm(sim.q_ib) @ T, "eci": T, "lvlh": R_il @ T}[frame]
        expected = quat_to_dcm(sim.q_ib).T @ T_i
        assert np.allclose(sim.torques["ext"], expected, rtol=1e-12, atol=1e-20), frame
    m = np.array([0.01, -0.02, 0.005])
    assert np.allclose(sim.torques["residual"], np.cross(m, sim.b_body), rtol=1e-12, atol=1e-22)
    assert np.linalg.norm(sim.torques["residual"]) > 1e-8
