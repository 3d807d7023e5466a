"""The Sun in ECI against astropy's geometric Sun (offline, 'builtin' ephemeris:
get_body_barycentric('sun') - get_body_barycentric('earth')), over random dates 1950..2050;
the per-step interpolator against the full evaluation; and a low-precision almanac formula as an
ephemeris-independent sanity check. Tolerances: direction 1 arcsec (issue), distance 1 km.
"""
import numpy as np
import pytest
from astropy.utils import iers

iers.conf.auto_download = False
from astropy.coordinates import get_body_barycentric, solar_system_ephemeris  # noqa: E402
from astropy.time import Time  # noqa: E402

from classhil.core import sun, timescale  # noqa: E402

ARCSEC = np.radians(1.0 / 3600.0)
pytestmark = pytest.mark.filterwarnings("ignore:ERFA function")


def _ang(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b))


@pytest.fixture(scope="module")
def dates():
    rng = np.random.default_rng(1950)
    jd_utc = Time("1950-01-01", scale="utc").jd + rng.uniform(0.0, 100.0 * 365.25, 60)
    return Time(jd_utc, format="jd", scale="utc")


def test_sun_direction_and_distance_match_astropy(dates):
    with solar_system_ephemeris.set("builtin"):
        ref = (get_body_barycentric("sun", dates) - get_body_barycentric("earth", dates)).xyz.to_value("km").T
    worst_ang = worst_d = 0.0
    for t, r_ref in zip(dates, ref):
        r = sun.sun_eci((t.jd1, t.jd2))
        worst_ang = max(worst_ang, _ang(r, r_ref))
        worst_d = max(worst_d, abs(np.linalg.norm(r) - np.linalg.norm(r_ref)))
    print(f"Sun vs astropy 1950..2050: worst direction {worst_ang / ARCSEC:.2e} arcsec, distance {worst_d:.3f} km")
    assert worst_ang < 1.0 * ARCSEC
    assert worst_d < 1.0


def test_sun_low_precision_almanac():
    # Astronomical Almanac low-precision Sun (0.01 deg, apparent): independent of ERFA's ephemeris.
    for jd in (2433282.5, 2451545.0, 2460310.25, 2469807.5):
        n = jd - 2451545.0
        L = np.radians((280.460 + 0.9856474 * n) % 360.0)
        g = np.radians((357.528 + 0.9856003 * n) % 360.0)
        lam = L + np.radians(1.915) * np.sin(g) + np.radians(0.020) * np.sin(2 * g)
        eps = np.radians(23.439 - 4e-7 * n)
        R = 1.00014 - 0.01671 * np.cos(g) - 0.00014 * np.cos(2 * g)
        u_ref = np.array([np.cos(lam), np.cos(eps) * np.sin(lam), np.sin(eps) * np.sin(lam)])
        r = sun.sun_eci(jd)
        # precession to the mean equinox of date (~50"/yr) and aberration (20") are inside 0.05 deg
        # over +-50 years; distance within 1e-4 au.
        assert np.degrees(_ang(r, u_ref)) < 0.05 + abs(n) / 365.25 * 50.3 / 3600.0
        assert abs(np.linalg.norm(r) / 149597870.7 - R) < 2e-4


def test_interpolator_within_its_window():
    valid = sun.SunInterpolator.VALID_S
    worst_ang = worst_d = 0.0
    for ep in (timescale.jd_from_utc(1999, 6, 1, 0, 0, 0.0), timescale.jd_from_utc(2026, 12, 14, 3, 0, 0.0),
               timescale.jd_from_utc(2040, 1, 3, 18, 0, 0.0)):
        s = sun.SunInterpolator(ep)
        for dt in np.linspace(-valid, valid, 25):
            t = timescale.jd_add_seconds(ep, dt)
            a, b = s(t), sun.sun_eci(t)
            worst_ang = max(worst_ang, _ang(a, b))
            worst_d = max(worst_d, abs(np.linalg.norm(a) - np.linalg.norm(b)))
    print(f"Sun interpolator over +-{valid} s: worst direction {worst_ang / ARCSEC:.2e} arcsec, distance {worst_d:.3f} km")
    assert worst_ang < 0.01 * ARCSEC
    assert worst_d < 5.0
