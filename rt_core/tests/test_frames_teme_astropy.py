"""TEME -> ECI (GCRS) and ECI <-> ECEF (GCRS <-> ITRS) against astropy, offline.

astropy's TEME -> ITRS is GMST 1982 + polar motion (s' = 0) and its GCRS <-> ITRS goes through CIRS
with IAU 2006/2000A; its velocities come from finite differences of the whole transform, so they
are an independent check of our analytic Earth-rotation terms. The Earth orientation values (UT1-UTC,
x_p, y_p) are read from astropy's bundled IERS table at each date and fed to ours, so both sides use
the same EOP. Tolerances: 1 m in position (the issue's figure) and 1 mm/s in velocity for TEME -> GCRS;
1 mm and 1 mm/s for GCRS <-> ITRS, which is the same ERFA model on both sides.
"""
import numpy as np
import pytest
from astropy.utils import iers

iers.conf.auto_download = False  # never reach the network
import astropy.units as u  # noqa: E402
from astropy.coordinates import GCRS, ITRS, TEME, CartesianDifferential, CartesianRepresentation  # noqa: E402
from astropy.coordinates.builtin_frames.utils import get_polar_motion  # noqa: E402
from astropy.time import Time  # noqa: E402

from classhil.core import frames  # noqa: E402

RNG = np.random.default_rng(20261214)


def _leo_states(n):
    """Random LEO states: altitude 300..1500 km, any plane, near-circular to e ~ 0.05."""
    out = []
    for _ in range(n):
        rmag = 6378.137 + RNG.uniform(300.0, 1500.0)
        rhat = RNG.normal(size=3)
        rhat /= np.linalg.norm(rhat)
        t = np.cross(rhat, RNG.normal(size=3))
        t /= np.linalg.norm(t)
        vmag = np.sqrt(398600.4418 / rmag) * RNG.uniform(0.97, 1.03)
        out.append((rmag * rhat, vmag * (t + RNG.uniform(-0.05, 0.05) * rhat)))
    return out


DATES = [Time(d, scale="utc") for d in ("2001-03-21T06:00:00", "2008-07-04T23:59:30.5", "2012-06-30T12:00:00",
                                         "2016-12-31T18:30:00", "2019-11-02T03:14:15.9", "2022-09-15T00:00:00.25")]


def _eop(t):
    xp, yp = get_polar_motion(t)
    return {"dut1_s": float(t.delta_ut1_utc), "xp_rad": float(xp), "yp_rad": float(yp)}


@pytest.fixture(scope="module")
def teme_cases():
    cases = []
    for t in DATES:
        for r, v in _leo_states(4):
            cases.append((t, r, v))
    return cases


def test_teme_to_gcrs_within_1m_of_astropy(teme_cases):
    worst_r = worst_v = 0.0
    for t, r, v in teme_cases:
        teme = TEME(CartesianRepresentation(r * u.km, differentials=CartesianDifferential(v * u.km / u.s)), obstime=t)
        g = teme.transform_to(GCRS(obstime=t))
        r_ref = g.cartesian.xyz.to_value(u.km)
        v_ref = g.cartesian.differentials["s"].d_xyz.to_value(u.km / u.s)
        r_ours, v_ours = frames.teme_to_eci((t.jd1, t.jd2), r, v, eop=_eop(t))
        worst_r = max(worst_r, np.linalg.norm(r_ours - r_ref) * 1e3)
        worst_v = max(worst_v, np.linalg.norm(v_ours - v_ref) * 1e3)
    print(f"TEME->GCRS vs astropy: worst |dr| = {worst_r:.3e} m, |dv| = {worst_v:.3e} m/s over {len(teme_cases)} states")
    assert worst_r < 1.0
    assert worst_v < 1e-3


def test_teme_to_gcrs_eop_zero_is_close_too(teme_cases):
    # Our zero-EOP default against astropy with real EOP: TEME->GCRS hardly depends on UT1 and
    # polar motion (they enter only through GMST82 - ERA and s'), so it still lands within 1 m.
    t, r, v = teme_cases[0]
    g = TEME(CartesianRepresentation(r * u.km), obstime=t).transform_to(GCRS(obstime=t))
    r_ours = frames.teme_to_eci((t.jd1, t.jd2), r)
    assert np.linalg.norm(r_ours - g.cartesian.xyz.to_value(u.km)) * 1e3 < 1.0


def test_gcrs_itrs_round_trip_against_astropy(teme_cases):
    worst_r = worst_v = worst_back = 0.0
    for t, r, v in teme_cases[::2]:
        eop = _eop(t)
        gc = GCRS(CartesianRepresentation(r * u.km, differentials=CartesianDifferential(v * u.km / u.s)), obstime=t)
        it = gc.transform_to(ITRS(obstime=t))
        r_ref = it.cartesian.xyz.to_value(u.km)
        v_ref = it.cartesian.differentials["s"].d_xyz.to_value(u.km / u.s)
        r_e, v_e = frames.eci_to_ecef((t.jd1, t.jd2), r, v, eop=eop)
        worst_r = max(worst_r, np.linalg.norm(r_e - r_ref) * 1e3)
        worst_v = max(worst_v, np.linalg.norm(v_e - v_ref) * 1e3)
        r_b, v_b = frames.ecef_to_eci((t.jd1, t.jd2), r_e, v_e, eop=eop)
        worst_back = max(worst_back, np.linalg.norm(r_b - r) * 1e3, np.linalg.norm(v_b - v) * 1e3)
        R = frames.gcrs_to_itrs_matrix((t.jd1, t.jd2), eop=eop)
        assert np.allclose(R @ r, r_e, atol=1e-9, rtol=0)
    print(f"GCRS->ITRS vs astropy: worst |dr| = {worst_r:.3e} m, |dv| = {worst_v:.3e} m/s; round trip {worst_back:.1e}")
    assert worst_r < 1e-3
    assert worst_v < 1e-3
    assert worst_back < 1e-6


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="r_km"):
        frames.teme_to_eci(2459000.5, [1.0, 2.0])
    with pytest.raises(ValueError, match="v_km_s"):
        frames.teme_to_eci(2459000.5, [7000.0, 0, 0], [[1.0, 2.0, 3.0], [1, 2, 3]])
    with pytest.raises(ValueError, match="jd_utc"):
        frames.eci_to_ecef(float("nan"), [7000.0, 0, 0])
    with pytest.raises(ValueError, match="eop"):
        frames.teme_to_eci(2459000.5, [7000.0, 0, 0], eop={"dut1": 0.1})
