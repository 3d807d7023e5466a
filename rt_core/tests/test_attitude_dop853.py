"""Attitude dynamics against an independent high-accuracy integration (issue 4, Accuracy):
after 100 simulated minutes at 5 ms, the simulation's RK4 (chl_sim_step, torques off) agrees with scipy's
DOP853 (rtol 1e-12) on the same equations (eq. 6-8) within 1e-6 rad in attitude and 1e-9 rad/s in rate,
for random inertias and initial rates."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from classhil.core import Simulation
import sys, os  # noqa: E401
sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config, quat_angle, random_inertia

T_END = 100 * 60.0


def rhs(t, x, J, Ji):
    q, w = x[:4], x[4:]
    q1, q2, q3, q4 = q
    E = np.array([[-q2, -q3, -q4], [q1, -q4, q3], [q4, q1, -q2], [-q3, q2, q1]])   # eq. 7
    qd = 0.5 * E @ w
    wd = Ji @ (-np.cross(w, J @ w))                                                # eq. 8
    return np.concatenate((qd, wd))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_rk4_matches_dop853(seed):
    rng = np.random.default_rng(seed)
    J = random_inertia(rng)
    q0 = rng.normal(size=4)
    q0 /= np.linalg.norm(q0)
    w0 = rng.uniform(-3, 3, 3) * np.pi / 180
    cfg = base_config(sim={"env_every": 10**9},
                      attitude={"q": q0.tolist(), "omega_rad_s": w0.tolist()},
                      spacecraft={"inertia_kg_m2": J.tolist()})
    sim = Simulation.from_dict(cfg)
    J_sim = sim.inertia
    sim.step(int(round(T_END / sim.dt)))
    assert sim.time == pytest.approx(T_END, abs=1e-6)
    ref = solve_ivp(rhs, (0, T_END), np.concatenate((q0, w0)), method="DOP853", rtol=1e-12, atol=1e-14,
                    args=(J_sim, np.linalg.inv(J_sim)))
    assert ref.success
    q_ref, w_ref = ref.y[:4, -1], ref.y[4:, -1]
    ang = quat_angle(sim.q_ib, q_ref)
    dw = np.max(np.abs(sim.omega_b - w_ref))
    print(f"seed {seed}: |w0| = {np.degrees(np.linalg.norm(w0)):.2f} deg/s, attitude error {ang:.2e} rad, "
          f"rate error {dw:.2e} rad/s")
    assert ang < 1e-6
    assert dw < 1e-9
