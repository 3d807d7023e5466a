"""Aerodynamic (eq. 9-11) and solar-radiation-pressure (eq. 14-15) forces and torques against hand-computed
cases (normal incidence, oblique, grazing, facing away), the SRP pressure (1366 W/m^2 / c at 1 AU, scaled by
the illuminated fraction), and through the simulation: zero SRP in umbra, scaled in penumbra, relative wind
of the co-rotating atmosphere."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config, quat_to_dcm  # noqa: E402

from classhil._cffi import load  # noqa: E402
from classhil.core import Simulation  # noqa: E402

ffi, lib = load("_core")
C = 299792458.0
AU = 1.495978707e11


def plate(area, n, cp, cd=2.2, rs=0.1, rd=0.2):
    p = ffi.new("chl_plate_t[1]")
    p[0].area_m2, p[0].n_b, p[0].r_cp_b, p[0].cd, p[0].r_spec, p[0].r_diff = area, n, cp, cd, rs, rd
    return p, ffi.new("double[1][3]", [cp])


def aero(p, rcp, rho, v):
    T, F = ffi.new("double[3]"), ffi.new("double[3]")
    lib.chl_torque_aero(p, rcp, 1, rho, list(v), T, F)
    return np.array(list(T)), np.array(list(F))


def srp(p, rcp, P, s):
    T, F = ffi.new("double[3]"), ffi.new("double[3]")
    lib.chl_torque_srp(p, rcp, 1, P, list(s), T, F)
    return np.array(list(T)), np.array(list(F))


RHO, CD, S = 3.0e-12, 2.2, 0.03405
CP = [0.05, 0.02, -0.1]


def test_aero_normal_incidence():
    p, rcp = plate(S, [1, 0, 0], CP)
    v = np.array([7600.0, 0, 0])
    T, F = aero(p, rcp, RHO, v)
    F_hand = np.array([-0.5 * RHO * CD * S * 7600.0**2, 0, 0])       # -1/2 rho Cd S v^2 along v
    assert np.allclose(F, F_hand, rtol=1e-14)
    assert np.allclose(T, np.cross(CP, F_hand), rtol=1e-14, atol=1e-30)


def test_aero_oblique_grazing_and_away():
    p, rcp = plate(S, [1, 0, 0], CP)
    th = np.radians(60)
    v = 7600.0 * np.array([np.cos(th), np.sin(th), 0])
    T, F = aero(p, rcp, RHO, v)
    F_hand = -0.5 * RHO * CD * S * 7600.0 * v * np.cos(th)           # |v| v S cos(theta)
    assert np.allclose(F, F_hand, rtol=1e-13)
    for v in ([0, 7600.0, 0], [-7600.0, 100.0, 0]):                  # grazing; plate facing away (wake)
        T, F = aero(p, rcp, RHO, v)
        assert np.all(F == 0) and np.all(T == 0)


def test_srp_pressure_and_eclipse_scaling():
    P1 = lib.chl_srp_pressure(1366.0, AU, 1.0)
    assert P1 == pytest.approx(1366.0 / C, rel=1e-15)                 # 4.5565e-6 N/m^2
    assert lib.chl_srp_pressure(1366.0, 0.983 * AU, 1.0) == pytest.approx(1366.0 / C / 0.983**2, rel=1e-14)
    assert lib.chl_srp_pressure(1366.0, AU, 0.0) == 0.0               # umbra
    assert lib.chl_srp_pressure(1366.0, AU, 0.37) == pytest.approx(0.37 * P1, rel=1e-15)   # penumbra


def test_srp_normal_oblique_away():
    rs, rd = 0.3, 0.25
    p, rcp = plate(S, [0, 0, 1], CP, rs=rs, rd=rd)
    P = 1366.0 / C
    T, F = srp(p, rcp, P, [0, 0, 1])
    F_hand = -P * S * (1 + rs + 2 * rd / 3) * np.array([0, 0, 1.0])  # absorbed + specular + diffuse
    assert np.allclose(F, F_hand, rtol=1e-14)
    assert np.allclose(T, np.cross(CP, F_hand), rtol=1e-13, atol=1e-30)
    th = np.radians(40)
    s = np.array([np.sin(th), 0, np.cos(th)])
    T, F = srp(p, rcp, P, s)
    n = np.array([0, 0, 1.0])
    F_hand = -P * S * np.cos(th) * (2 * (rd / 3 + rs * np.cos(th)) * n + (1 - rs) * s)
    assert np.allclose(F, F_hand, rtol=1e-14)
    assert np.allclose(T, np.cross(CP, F_hand), rtol=1e-13, atol=1e-30)
    for s in ([1, 0, 0], [0, 0.6, -0.8]):                             # grazing, facing away
        T, F = srp(p, rcp, P, s)
        assert np.all(F == 0) and np.all(T == 0)


def _sim(**kw):
    cfg = base_config(sim={"dt_s": 1.0}, spacecraft={"com_m": [0.01, -0.004, 0.03]}, **kw)
    cfg["torques"].update(aero=True, srp=True)
    return Simulation.from_dict(cfg)


def _srp_expected(sim):
    sc = sim._cfg.sc
    n = sc.n_plates
    rcp = ffi.new("double[][3]", [[sc.plate[i].r_cp_b[j] - sc.com_b[j] for j in range(3)] for i in range(n)])
    P = lib.chl_srp_pressure(1366.0, sim._st.sun_dist_m, sim.eclipse)
    T = ffi.new("double[3]")
    lib.chl_torque_srp(sc.plate, rcp, n, P, list(sim.sun_body), T, ffi.NULL)
    return np.array(list(T)), P


def test_srp_through_sim_sunlit_penumbra_umbra():
    sim = _sim(attitude={"q": [0.9, 0.1, -0.3, 0.2], "omega_deg_s": [0.5, -0.3, 0.2]})
    seen = {"sun": 0, "pen": 0, "umbra": 0}
    while sim.time < 95 * 60 and min(seen.values()) < 2:
        sim.step(1)
        sim.set_attitude(sim.q_ib, sim.omega_b)           # torques at the current state
        f = sim.eclipse
        T_exp, P = _srp_expected(sim)
        T = sim.torques["srp"]
        if f == 0.0:
            seen["umbra"] += 1
            assert np.all(T == 0.0)
        else:
            seen["sun" if f == 1.0 else "pen"] += 1
            assert np.allclose(T, T_exp, rtol=1e-12, atol=1e-30)
            assert np.linalg.norm(T) > 0
    print("samples:", seen)
    assert min(seen.values()) >= 2, seen


def test_aero_relative_wind_through_sim():
    sim = _sim(attitude={"q": [0.7, 0.2, -0.1, 0.4]})
    R = quat_to_dcm(sim.q_ib)
    # co-rotating atmosphere: omega_E along the Earth's axis at the date (ITRS z in GCRS, from the
    # full IAU 2006/2000A matrix), not along ECI z, which precession has tilted by ~0.15 deg
    from classhil.core.frames import gcrs_to_itrs_matrix
    axis = np.asarray(gcrs_to_itrs_matrix(sim.jd_utc))[2]
    wE = 7.292115e-5 * axis
    v_rel = sim.v_eci - np.cross(wE, sim.r_eci)
    assert np.allclose(sim.v_rel_b, R.T @ v_rel, rtol=1e-12)
    v_rel_z = sim.v_eci - np.cross([0, 0, 7.292115e-5], sim.r_eci)
    assert np.linalg.norm(R.T @ v_rel_z - sim.v_rel_b) > 0.1            # the ECI-z shortcut differs
    sc = sim._cfg.sc
    rcp = ffi.new("double[][3]", [[sc.plate[i].r_cp_b[j] - sc.com_b[j] for j in range(3)] for i in range(6)])
    T = ffi.new("double[3]")
    lib.chl_torque_aero(sc.plate, rcp, 6, sim.rho, list(sim.v_rel_b), T, ffi.NULL)
    assert np.allclose(sim.torques["aero"], list(T), rtol=1e-12)
    assert sim.rho > 0 and np.linalg.norm(sim.torques["aero"]) > 0
