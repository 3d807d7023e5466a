"""The ISS orbit through the simulation (examples/iss_orbit.toml; paper Figures 6-7, Table 3):
period within 0.1 min of the TLE's (1440 / mean motion), specific angular momentum |r x v| constant within
0.1 % over 300 min, apogee and perigee reported; and the default Hermite interpolation of SGP4 within 1 m
of SGP4 evaluated every step (measured, with the errors of coarser node spacings printed)."""
import numpy as np
import pytest

from classhil import config
from classhil.core import Simulation
from classhil.paths import EXAMPLES_DIR

MU_KM = 398600.8        # WGS-72, as SGP4
RE_KM = 6378.137


def _iss_doc(**sim):
    doc = config.read_toml(EXAMPLES_DIR / "iss_orbit.toml")
    doc["sim"].update(sim)
    doc["torques"] = {"gravity_gradient": False, "aero": False, "srp": False, "residual_dipole": False}
    return doc


def test_iss_orbit_period_angular_momentum_apsides():
    doc = _iss_doc(dt_s=1.0, env_every=10**9)
    sim = Simulation.from_dict(doc)
    n_revday = float(doc["orbit"]["tle_line2"][52:63])
    ecc = float("0." + doc["orbit"]["tle_line2"][26:33])
    T_tle = 1440.0 / n_revday
    t, r, v = [], [], []
    while sim.time < 300 * 60:
        sim.step(10)
        t.append(sim.time)
        r.append(sim.r_eci / 1e3)
        v.append(sim.v_eci / 1e3)
    t, r, v = np.array(t), np.array(r), np.array(v)
    # period: mean time between ascending-node crossings (z from - to +), linearly interpolated
    z = r[:, 2]
    i = np.where((z[:-1] < 0) & (z[1:] >= 0))[0]
    tc = t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])
    T_sim = np.mean(np.diff(tc)) / 60
    h = np.linalg.norm(np.cross(r, v), axis=1)
    a = (MU_KM * (T_tle * 60 / (2 * np.pi)) ** 2) ** (1 / 3)
    h_tle = np.sqrt(MU_KM * a * (1 - ecc**2))
    rn = np.linalg.norm(r, axis=1)
    vn = np.linalg.norm(v, axis=1)
    # the paper's Table 3: apogee and perigee speeds, hand-calculated (vis-viva with a = (r_a + r_p) / 2 of the
    # simulated apsides) vs simulated
    r_a, r_p = rn.max(), rn.min()
    a_ap = (r_a + r_p) / 2
    v_exp = {k: np.sqrt(MU_KM * (2 / rr - 1 / a_ap)) for k, rr in (("apogee", r_a), ("perigee", r_p))}
    v_sim = {"apogee": vn[np.argmax(rn)], "perigee": vn[np.argmin(rn)]}
    print(f"ISS: period {T_sim:.3f} min (TLE {T_tle:.3f} min, paper 92.83); h = {h.mean():.1f} km^2/s "
          f"(TLE {h_tle:.1f}, paper 52070), variation {(h.max() - h.min()) / h.mean() * 100:.4f} %; "
          f"apogee {r_a:.1f} km (alt {r_a - RE_KM:.1f}; paper 6807), perigee {r_p:.1f} km "
          f"(alt {r_p - RE_KM:.1f}; paper 6790)")
    for k in ("apogee", "perigee"):
        print(f"  Table 3 {k}: expected (vis-viva) {v_exp[k]:.4f} km/s, simulated {v_sim[k]:.4f} km/s, "
              f"error {abs(v_sim[k] - v_exp[k]) / v_exp[k] * 100:.3f} %")
        assert abs(v_sim[k] - v_exp[k]) / v_exp[k] < 1e-3     # measured 0.03 %; the paper: 0.106 %, 0.013 %
    assert len(tc) >= 3
    assert abs(T_sim - T_tle) < 0.1
    assert (h.max() - h.min()) / h.mean() < 1e-3
    assert abs(h.mean() - h_tle) / h_tle < 1e-2
    assert 6650 < rn.min() < rn.max() < 6850


def _track(sgp4_dt_s, t_end, dt):
    sim = Simulation.from_dict(_iss_doc(dt_s=dt, env_every=10**9) | {"orbit": {
        **config.read_toml(EXAMPLES_DIR / "iss_orbit.toml")["orbit"], "sgp4_dt_s": sgp4_dt_s}})
    out = []
    while sim.time < t_end:
        sim.step(7)
        out.append(np.concatenate((sim.r_eci, sim.v_eci)))
    return np.array(out)


def test_hermite_interpolation_error_below_1m():
    t_end, dt = 93 * 60.0, 0.5
    ref = _track(0.0, t_end, dt)
    errs = {}
    for h in (10.0, 30.0, 60.0):
        x = _track(h, t_end, dt)
        errs[h] = (np.max(np.linalg.norm(x[:, :3] - ref[:, :3], axis=1)),
                   np.max(np.linalg.norm(x[:, 3:] - ref[:, 3:], axis=1)))
    print("Hermite vs SGP4 every step over one orbit: " +
          ", ".join(f"nodes {h:.0f} s: {e[0]:.4f} m, {e[1] * 1e3:.3f} mm/s" for h, e in errs.items()))
    assert errs[10.0][0] < 1.0           # the default node spacing keeps the position error under 1 m
    # SGP4's own velocity is not exactly the derivative of its position (python-sgp4: up to ~2-3 cm/s for
    # this TLE); the Hermite velocity is the derivative of the interpolant, so it differs by that much.
    assert errs[10.0][1] < 5e-2
