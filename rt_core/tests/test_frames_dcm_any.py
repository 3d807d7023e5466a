"""chl_frame_dcm (any frame to any frame, in C) against external references:
- TEME -> ECI as a matrix: astropy's TEME -> GCRS of three 7000 km axis vectors (offline), 1 m;
- ECEF -> ECI: astropy's ITRS -> GCRS, 1 mm at 7000 km;
- NED: numerical derivatives of the closed-form WGS-84 forward transform (north = d r/d lat,
  east = d r/d lon, down = -d r/d h), 1e-9 rad; and the IGRF field in NED equal to igrf_geodetic,
  which rotates with its own code, within 1e-6 nT;
- LVLH as the paper defines it; every pair orthonormal and consistent (R_ab R_bc = R_ac)."""
import itertools

import numpy as np
import pytest
from astropy.utils import iers

iers.conf.auto_download = False  # never reach the network
import astropy.units as u  # noqa: E402
from astropy.coordinates import GCRS, ITRS, TEME, CartesianRepresentation  # noqa: E402
from astropy.time import Time  # noqa: E402

from classhil.core import frames, igrf, timescale  # noqa: E402

T = Time("2024-05-17T08:31:12.5", scale="utc")
JD = (T.jd1, T.jd2)
R_ECI = np.array([5123.0, -4100.0, 2300.0])
V_ECI = np.array([3.9, 5.1, -4.6])
KW = dict(jd_utc=JD, r_eci_km=R_ECI, v_eci_km_s=V_ECI)


def test_teme_and_ecef_matrices_against_astropy():
    a = 7000.0 * np.eye(3)
    R = frames.frame_dcm("eci", "teme", JD)
    g = TEME(CartesianRepresentation(a.T * u.km), obstime=T).transform_to(GCRS(obstime=T))
    worst_teme = np.abs(R @ a - g.cartesian.xyz.to_value(u.km)).max() * 1e3
    R = frames.frame_dcm("eci", "ecef", JD)
    g = ITRS(CartesianRepresentation(a.T * u.km), obstime=T).transform_to(GCRS(obstime=T))
    worst_ecef = np.abs(R @ a - g.cartesian.xyz.to_value(u.km)).max() * 1e3
    print(f"frame_dcm vs astropy: TEME->ECI {worst_teme:.2e} m, ECEF->ECI {worst_ecef:.2e} m at 7000 km")
    # astropy uses its bundled IERS UT1-UTC and polar motion, we the zero default: ~0.3 s of UT1
    # moves ECEF by ~150 m at 7000 km but TEME -> ECI by < 1 m (see test_frames_teme_astropy.py).
    assert worst_teme < 1.0
    eop = {"dut1_s": float(T.delta_ut1_utc)}
    from astropy.coordinates.builtin_frames.utils import get_polar_motion
    eop["xp_rad"], eop["yp_rad"] = (float(x) for x in get_polar_motion(T))
    R = frames.frame_dcm("eci", "ecef", JD, eop=eop)
    assert np.abs(R @ a - g.cartesian.xyz.to_value(u.km)).max() * 1e3 < 1e-3


def test_ned_is_the_wgs84_local_frame():
    R_ne = frames.frame_dcm("ned", "ecef", **KW)
    r_ecef = frames.eci_to_ecef(JD, R_ECI)
    lat, lon, h = frames.ecef_to_geodetic(r_ecef)
    d = 1e-4   # deg: central-difference truncation ~1e-12, rounding of km values ~4e-11
    north = frames.geodetic_to_ecef(lat + d, lon, h) - frames.geodetic_to_ecef(lat - d, lon, h)
    east = frames.geodetic_to_ecef(lat, lon + d, h) - frames.geodetic_to_ecef(lat, lon - d, h)
    up = frames.geodetic_to_ecef(lat, lon, h + 1.0) - frames.geodetic_to_ecef(lat, lon, h - 1.0)
    ref = np.array([north / np.linalg.norm(north), east / np.linalg.norm(east), -up / np.linalg.norm(up)])
    assert np.abs(R_ne - ref).max() < 1e-9


def test_field_in_ned_ecef_eci_agree_with_igrf_geodetic():
    year = timescale.decimal_year(JD)
    r_ecef = frames.eci_to_ecef(JD, R_ECI)
    lat, lon, h = frames.ecef_to_geodetic(r_ecef)
    b_ned = np.array(igrf.igrf_geodetic("igrf14", year, lat, lon, h))             # nT
    b_ecef = igrf.igrf_ecef("igrf14", year, r_ecef * 1e3) * 1e9                     # T -> nT
    b_eci = igrf.igrf_eci("igrf14", JD, R_ECI * 1e3) * 1e9
    assert np.abs(frames.convert_vector(b_ecef, "ecef", "ned", **KW) - b_ned).max() < 1e-6
    assert np.abs(frames.convert_vector(b_eci, "eci", "ned", **KW) - b_ned).max() < 1e-6
    assert np.linalg.norm(b_ned) > 1e4   # a real field, not zeros


def test_lvlh_and_every_pair_is_a_consistent_rotation():
    R_li = frames.frame_dcm("lvlh", "eci", **KW)
    h = np.cross(R_ECI, V_ECI)
    assert np.allclose(R_li[2], -R_ECI / np.linalg.norm(R_ECI), atol=1e-15)
    assert np.allclose(R_li[1], -h / np.linalg.norm(h), atol=1e-15)
    assert np.allclose(R_li[0], np.cross(R_li[1], R_li[2]), atol=1e-15)
    n = 0
    for a, b, c in itertools.product(frames.FRAMES, repeat=3):
        Rab, Rbc, Rac = (frames.frame_dcm(x, y, **KW) for x, y in ((a, b), (b, c), (a, c)))
        assert np.abs(Rab @ Rbc - Rac).max() < 1e-14, (a, b, c)
        assert np.abs(Rab @ Rab.T - np.eye(3)).max() < 1e-14 and np.linalg.det(Rab) > 0.999999
        n += 1
    assert n == len(frames.FRAMES) ** 3 == 125


def test_errors_name_the_argument():
    with pytest.raises(ValueError, match="r_eci_km"):
        frames.frame_dcm("ned", "eci", JD)
    with pytest.raises(ValueError, match="v_eci_km_s"):
        frames.frame_dcm("lvlh", "eci", JD, r_eci_km=R_ECI)
    with pytest.raises(ValueError, match="LVLH/NED"):
        frames.frame_dcm("lvlh", "eci", JD, r_eci_km=R_ECI, v_eci_km_s=2 * R_ECI)
    with pytest.raises(ValueError, match="to_frame"):
        frames.frame_dcm("body", "eci")
    with pytest.raises(ValueError, match="jd_utc"):
        frames.frame_dcm("ned", "eci", r_eci_km=R_ECI)
