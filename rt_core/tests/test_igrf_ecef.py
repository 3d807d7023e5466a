"""The ECEF fast path (chl_igrf_eval_ecef) against the NED outputs rotated to ECEF, and the poles.

The NED -> ECEF rotations here are written out independently (local north/east/down unit vectors of
the geocentric sphere and of the WGS-84 ellipsoid, closed-form geodetic -> ECEF).
"""
import numpy as np
import pytest

from classhil.core import igrf_ecef, igrf_geocentric, igrf_geodetic

A_WGS84 = 6378137.0
F_WGS84 = 1 / 298.257223563
E2 = F_WGS84 * (2 - F_WGS84)
TOL_T = 1e-15  # 1e-6 nT


def ned_basis(lat, lon):
    """Rows: north, east, down unit vectors in ECEF for latitude lat (geocentric or geodetic), rad."""
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    north = np.stack([-sl * co, -sl * so, cl], axis=-1)
    east = np.stack([-so, co, np.zeros_like(lon)], axis=-1)
    down = np.stack([-cl * co, -cl * so, -sl], axis=-1)
    return north, east, down


def to_ecef(ned, lat, lon):
    n, e, d = ned_basis(lat, lon)
    return (ned[0][:, None] * n + ned[1][:, None] * e + ned[2][:, None] * d) * 1e-9


@pytest.mark.parametrize("model", ["igrf13", "igrf14"])
def test_ecef_equals_geocentric_ned_rotated(model):
    rng = np.random.default_rng(11)
    n = 400
    years = rng.uniform(1900, 2025, n)
    r_km = rng.uniform(6350, 12000, n)
    colat = np.radians(rng.uniform(0, 180, n))
    lon = np.radians(rng.uniform(-180, 180, n))
    ned = igrf_geocentric(model, years, r_km, np.degrees(colat), np.degrees(lon))
    ref = to_ecef(ned, np.pi / 2 - colat, lon)
    pos = 1e3 * r_km[:, None] * np.stack([np.sin(colat) * np.cos(lon), np.sin(colat) * np.sin(lon),
                                          np.cos(colat)], axis=1)
    got = igrf_ecef(model, years, pos)
    err = np.abs(got - ref).max()
    print(f"{model} ECEF vs geocentric NED rotated: max |error| = {err:.2e} T")
    assert err < TOL_T


def test_ecef_equals_geodetic_ned_rotated():
    rng = np.random.default_rng(12)
    n = 400
    years = rng.uniform(1900, 2030, n)
    lat = np.radians(rng.uniform(-90, 90, n))
    lon = np.radians(rng.uniform(-180, 180, n))
    h_m = rng.uniform(-500, 2.0e6, n)
    nn = A_WGS84 / np.sqrt(1 - E2 * np.sin(lat) ** 2)
    pos = np.stack([(nn + h_m) * np.cos(lat) * np.cos(lon), (nn + h_m) * np.cos(lat) * np.sin(lon),
                    (nn * (1 - E2) + h_m) * np.sin(lat)], axis=1)
    ned = igrf_geodetic("igrf14", years, np.degrees(lat), np.degrees(lon), h_m / 1e3)
    err = np.abs(igrf_ecef("igrf14", years, pos) - to_ecef(ned, lat, lon)).max()
    print(f"igrf14 ECEF vs geodetic NED rotated: max |error| = {err:.2e} T")
    assert err < TOL_T


@pytest.mark.parametrize("z_sign", [1.0, -1.0])
def test_poles_finite_and_continuous(z_sign):
    r = 6.9e6
    pole = igrf_ecef("igrf14", 2026.0, [0.0, 0.0, z_sign * r])
    assert np.all(np.isfinite(pole))
    # approach the axis from several directions: the limit is the same vector
    eps = 1e-12  # 7 um off the axis: the field gradient (~1e-11 T/m) moves it by < 1e-16 T
    for az in np.radians([0, 45, 130, 250]):
        near = igrf_ecef("igrf14", 2026.0, [r * eps * np.cos(az), r * eps * np.sin(az), z_sign * r])
        assert np.abs(near - pole).max() < 1e-15
    # the geocentric form at the pole, for any longitude, is the same ECEF vector
    colat = 0.0 if z_sign > 0 else 180.0
    for lon in [0.0, 33.0, -120.0]:
        ned = igrf_geocentric("igrf14", 2026.0, r / 1e3, colat, lon)
        assert all(np.isfinite(ned))
        ecef = to_ecef([np.array([v]) for v in ned], np.radians(np.array([90.0 - colat])), np.radians(np.array([lon])))[0]
        assert np.abs(ecef - pole).max() < 1e-15
    # and the geodetic pole agrees with the ECEF one at the same point
    ned = igrf_geodetic("igrf14", 2026.0, 90.0 * z_sign, 10.0, (r - A_WGS84 * (1 - F_WGS84)) / 1e3)
    ecef = to_ecef([np.array([v]) for v in ned], np.radians(np.array([90.0 * z_sign])), np.radians(np.array([10.0])))[0]
    assert np.abs(ecef - pole).max() < 1e-15


def test_eci_is_ecef_rotated():
    """igrf_eci at an ECI point equals the ECEF field at the same point (positions converted by
    frames.eci_to_ecef), rotated back by frames.ecef_to_eci (any length unit: the field in nT)."""
    from classhil.core.frames import ecef_to_eci, eci_to_ecef
    from classhil.core.igrf import igrf_eci
    from classhil.core.timescale import decimal_year
    jd = 2461270.25  # 2026-08-16 18:00 UTC
    r_eci_km = np.array([[6900.0, 0.0, 0.0], [0.0, -4000.0, 5600.0], [1000.0, 2000.0, -6500.0]])
    b_eci = igrf_eci("igrf14", jd, r_eci_km * 1e3)
    b_ecef = igrf_ecef("igrf14", decimal_year(jd), eci_to_ecef(jd, r_eci_km) * 1e3)
    ref = ecef_to_eci(jd, b_ecef * 1e9) * 1e-9
    err = np.abs(b_eci - ref).max()
    assert err < 1e-15, err
    assert np.abs(b_eci - b_ecef).max() > 1e-7  # the rotation is not the identity
