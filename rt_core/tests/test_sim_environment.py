"""The environment as the simulation computes it at each step, against independent references:
B against ppigrf (IGRF-14) rotated to ECI by the full IAU 2006/2000A matrix, the Sun direction against the
full chl_sun_eci, eclipse and exponential density against the env functions, the fast ellipsoidal height
against eraGc2gd (chl_ecef_to_geodetic), the ECEF position against the full GCRS -> ITRS matrix, and the
body-axis truths against R(q)^T."""
import os
import sys
from datetime import datetime, timedelta

import numpy as np
import ppigrf
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config, quat_to_dcm  # noqa: E402

from classhil._cffi import load  # noqa: E402
from classhil.core import Simulation  # noqa: E402

ffi, lib = load("_core")


def _jd(sim):
    jd = ffi.new("chl_jd_t *")
    jd.jd1, jd.jd2 = sim.jd_utc
    return jd[0]


def test_environment_against_references():
    sim = Simulation.from_dict(base_config(sim={"dt_s": 1.0},
                                           attitude={"q": [0.9, 0.1, -0.3, 0.2], "omega_deg_s": [1, -2, 3]}))
    worst = {"B_nT": 0.0, "sun_rad": 0.0, "h_m": 0.0}
    for _ in range(40):
        sim.step(151)
        jd = _jd(sim)
        r, R = sim.r_eci, quat_to_dcm(sim.q_ib)
        # field: ppigrf in geocentric spherical components, to ECEF, to ECI
        Rei = ffi.new("double[3][3]")
        lib.chl_gcrs_to_itrs_matrix_full(jd, ffi.NULL, Rei)
        Rei = np.array([[Rei[i][j] for j in range(3)] for i in range(3)])
        re = Rei @ r
        # the sim's Earth rotation (incremental ERA, cached slow part) against the full IAU 2006/2000A matrix
        worst["r_ecef_m"] = max(worst.get("r_ecef_m", 0.0), np.max(np.abs(re - sim.r_ecef)))
        rk = np.linalg.norm(re) / 1e3
        th = np.arccos(re[2] / np.linalg.norm(re))
        ph = np.arctan2(re[1], re[0])
        date = datetime(2000, 1, 1, 12) + timedelta(days=(jd.jd1 - 2451545.0) + jd.jd2)
        Br, Bt, Bp = (float(np.ravel(x)[0]) for x in ppigrf.igrf_gc(rk, np.degrees(th), np.degrees(ph), date,
                                                                     coeff_fn=ppigrf.ppigrf.shc_fn))
        e_r = re / np.linalg.norm(re)
        e_t = np.array([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)])
        e_p = np.array([-np.sin(ph), np.cos(ph), 0.0])
        B_eci = Rei.T @ ((Br * e_r + Bt * e_t + Bp * e_p) * 1e-9)
        worst["B_nT"] = max(worst["B_nT"], np.max(np.abs(B_eci - sim.b_eci)) * 1e9)
        assert np.allclose(sim.b_body, R.T @ sim.b_eci, rtol=0, atol=1e-15)
        # Sun: the full model
        rs = ffi.new("double[3]")
        lib.chl_sun_eci(jd, rs)
        s = np.array(list(rs)) - r
        s /= np.linalg.norm(s)
        worst["sun_rad"] = max(worst["sun_rad"], np.arccos(min(1.0, float(s @ sim.sun_eci))))
        assert np.allclose(sim.sun_body, R.T @ sim.sun_eci, atol=1e-15)
        assert sim.eclipse == pytest.approx(lib.chl_eclipse_fraction(list(r), list(rs)), abs=1e-9)
        # height and density
        lat, lon, h = ffi.new("double *"), ffi.new("double *"), ffi.new("double *")
        lib.chl_ecef_to_geodetic(list(sim.r_ecef), lat, lon, h)
        worst["h_m"] = max(worst["h_m"], abs(h[0] - sim.altitude))
        assert sim.rho == pytest.approx(lib.chl_atm_exponential(sim.altitude), rel=1e-12)
    print("worst differences:", worst)
    assert worst["B_nT"] < 1.0            # ppigrf (IGRF-14) vs rt_core IGRF-14 + frames
    assert worst["sun_rad"] < 1e-6        # Sun Taylor expansion vs eraEpv00
    assert worst["h_m"] < 1e-3            # trig-free Bowring height vs eraGc2gd
    assert worst["r_ecef_m"] < 1e-3       # 0.03 mas at 7000 km: the cached slow part's bound


def test_nrlmsise00_through_the_sim():
    sim = Simulation.from_dict(base_config(sim={"dt_s": 1.0}, environment={"atmosphere": "nrlmsise00", "f107": 150,
                                                                           "f107a": 150, "ap": 4}))
    sim.step(100)
    jd = _jd(sim)
    lat, lon, h = ffi.new("double *"), ffi.new("double *"), ffi.new("double *")
    lib.chl_ecef_to_geodetic(list(sim.r_ecef), lat, lon, h)
    a = ffi.new("chl_atm_t *")
    a.model, a.f107, a.f107a, a.ap = lib.CHL_ATM_NRLMSISE00, 150, 150, 4
    rho = lib.chl_atm_nrlmsise00(a, jd, lat[0], lon[0], h[0])
    assert 1e-13 < sim.rho < 1e-10
    assert sim.rho == pytest.approx(rho, rel=1e-12)
