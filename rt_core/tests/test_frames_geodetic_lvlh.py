"""WGS-84 geodetic, spherical LLA (R = 6371.2 km) and the LVLH basis.

Reference for the geodetic inverse: the closed-form forward transform (written here, not ERFA's),
x = (N + h) cos(lat) cos(lon), y = (N + h) cos(lat) sin(lon), z = (N (1 - e^2) + h) sin(lat),
over random points including both poles, the equator, below the surface and up to 50 000 km.
Tolerance 1 mm in position and height.
"""
import numpy as np
import pytest

from classhil.core import frames
from classhil.core.timescale import ffi, lib

A = 6378.137
F = 1.0 / 298.257223563
E2 = F * (2.0 - F)


def forward(lat_deg, lon_deg, h_km):
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    n = A / np.sqrt(1.0 - E2 * np.sin(lat) ** 2)
    return np.stack([(n + h_km) * np.cos(lat) * np.cos(lon), (n + h_km) * np.cos(lat) * np.sin(lon),
                     (n * (1.0 - E2) + h_km) * np.sin(lat)], axis=-1)


@pytest.fixture(scope="module")
def points():
    rng = np.random.default_rng(11)
    lat = np.concatenate([rng.uniform(-90, 90, 400), [90.0, -90.0, 0.0, 89.9999999, -89.9999999, 45.0]])
    lon = np.concatenate([rng.uniform(-180, 180, 400), [0.0, 123.0, -179.5, 10.0, -10.0, 180.0]])
    h = np.concatenate([rng.choice([-5.0, 0.0, 400.0, 2000.0, 20200.0, 35786.0, 50000.0], 200),
                        rng.uniform(-5.0, 50000.0, 200), [0.0, 1000.0, 36000.0, 0.0, 5.0, 50000.0]])
    return lat, lon, h


def test_geodetic_inverse_within_1mm_of_closed_form(points):
    lat, lon, h = points
    r = forward(lat, lon, h)
    la, lo, hh = frames.ecef_to_geodetic(r)
    back = forward(la, lo, hh)
    err_pos = np.max(np.linalg.norm(back - r, axis=1)) * 1e6
    err_h = np.max(np.abs(hh - h)) * 1e6
    err_lat = np.max(np.abs(la - lat))
    print(f"geodetic inverse: worst position {err_pos:.3e} mm, height {err_h:.3e} mm, latitude {err_lat:.2e} deg")
    assert err_pos < 1.0 and err_h < 1.0
    assert err_lat < 1e-8
    off_pole = np.abs(lat) < 89.9
    dlon = (lo - lon + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(dlon[off_pole])) < 1e-9


def test_geodetic_forward_matches_closed_form(points):
    lat, lon, h = points
    assert np.max(np.linalg.norm(frames.geodetic_to_ecef(lat, lon, h) - forward(lat, lon, h), axis=-1)) < 1e-6


def test_geodetic_single_point_returns_floats():
    lat, lon, h = frames.ecef_to_geodetic([A + 500.0, 0.0, 0.0])
    assert isinstance(lat, float) and abs(lat) < 1e-12 and abs(lon) < 1e-12 and abs(h - 500.0) < 1e-9
    lat, lon, h = frames.ecef_to_geodetic([0.0, 0.0, 6356.752314245 + 10.0])   # north pole
    assert abs(lat - 90.0) < 1e-12 and abs(h - 10.0) < 1e-6


def test_spherical_lla_uses_mean_radius_6371_2_km():
    rng = np.random.default_rng(3)
    lat, lon, alt = rng.uniform(-90, 90, 100), rng.uniform(-180, 180, 100), rng.uniform(0, 2000, 100)
    r = frames.spherical_to_ecef(lat, lon, alt)
    assert np.allclose(np.linalg.norm(r, axis=1), 6371.2 + alt, rtol=0, atol=1e-9)
    assert np.allclose(r[:, 2], (6371.2 + alt) * np.sin(np.radians(lat)), rtol=0, atol=1e-9)
    la, lo, al = frames.ecef_to_spherical(r)
    assert np.allclose(la, lat, atol=1e-10) and np.allclose(lo, lon, atol=1e-10) and np.allclose(al, alt, atol=1e-9)


def test_lvlh_follows_the_paper():
    rng = np.random.default_rng(5)
    for _ in range(50):
        r = rng.normal(size=3) * 7000.0
        v = rng.normal(size=3) * 7.5
        R = frames.lvlh_basis(r, v)
        x, y, z = R[:, 0], R[:, 1], R[:, 2]
        h = np.cross(r, v)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-14) and abs(np.linalg.det(R) - 1.0) < 1e-14
        assert np.allclose(z, -r / np.linalg.norm(r), atol=1e-15)           # nadir
        assert np.allclose(y, -h / np.linalg.norm(h), atol=1e-15)           # opposite the orbit normal
        assert np.dot(x, v) > 0 and abs(np.dot(x, r)) < 1e-9               # along-track, horizontal
    # circular orbit: x is exactly the velocity direction
    r, v = np.array([7000.0, 0, 0]), np.array([0, 7.546 * np.cos(0.9), 7.546 * np.sin(0.9)])
    assert np.allclose(frames.lvlh_basis(r, v)[:, 0], v / np.linalg.norm(v), atol=1e-15)


def test_lvlh_degenerate_raises():
    with pytest.raises(ValueError, match="LVLH"):
        frames.lvlh_basis([7000.0, 0, 0], [1.0, 0, 0])
    with pytest.raises(ValueError, match="LVLH"):
        frames.lvlh_basis([0.0, 0, 0], [0, 7.5, 0])


def _m(a):
    return ffi.cast("double (*)[3]", ffi.from_buffer(a))


def test_frame_helpers_match_matrix_algebra():
    rng = np.random.default_rng(9)
    Rab = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    Rbc = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    X = rng.normal(size=(3, 3))
    v = rng.normal(size=3)
    out, Xa, va, vb = np.empty((3, 3)), np.empty((3, 3)), np.empty(3), np.empty(3)
    lib.chl_frame_compose(_m(Rab), _m(Rbc), _m(out))
    assert np.allclose(out, Rab @ Rbc, atol=1e-15)
    lib.chl_frame_similarity(_m(Rab), _m(X), _m(Xa))
    assert np.allclose(Xa, Rab @ X @ Rab.T, atol=1e-14)
    dp = lambda a: ffi.cast("double *", ffi.from_buffer(a))  # noqa: E731
    lib.chl_frame_apply(_m(Rab), dp(v), dp(va))
    lib.chl_frame_apply_t(_m(Rab), dp(va), dp(vb))
    assert np.allclose(va, Rab @ v, atol=1e-15) and np.allclose(vb, v, atol=1e-15)


def test_convert_between_frames_is_consistent():
    jd = (2460000.5, 0.123)
    r, v = np.array([6800.0, 1200.0, -300.0]), np.array([-1.0, 7.3, 1.2])
    # ECI <-> ECEF agrees with the state transform; TEME <-> ECI with teme_to_eci
    assert np.allclose(frames.convert_vector(r, "eci", "ecef", jd), frames.eci_to_ecef(jd, r), atol=1e-9)
    assert np.allclose(frames.convert_vector(r, "teme", "eci", jd), frames.teme_to_eci(jd, r), atol=1e-9)
    # LVLH: the position is (0, 0, -|r|) there, the velocity has no y component
    assert np.allclose(frames.convert_vector(r, "eci", "lvlh", r_eci_km=r, v_eci_km_s=v), [0, 0, -np.linalg.norm(r)], atol=1e-9)
    assert abs(frames.convert_vector(v, "eci", "lvlh", r_eci_km=r, v_eci_km_s=v)[1]) < 1e-12
    # a round trip through every frame returns the vector; rotations compose
    x = np.array([0.3, -0.2, 0.9])
    kw = dict(jd_utc=jd, r_eci_km=r, v_eci_km_s=v)
    y = x
    for a, b in (("eci", "teme"), ("teme", "ecef"), ("ecef", "lvlh"), ("lvlh", "eci")):
        y = frames.convert_vector(y, a, b, **kw)
    assert np.allclose(y, x, atol=1e-14)
    R_eb = np.linalg.qr(np.random.default_rng(2).normal(size=(3, 3)))[0]
    R_fb = frames.convert_rotation(R_eb, "eci", "ecef", jd)
    assert np.allclose(R_fb @ x, frames.convert_vector(R_eb @ x, "eci", "ecef", jd), atol=1e-14)
    with pytest.raises(ValueError, match="from_frame"):
        frames.frame_dcm("eci", "j2000")
    with pytest.raises(ValueError, match="r_eci_km"):
        frames.frame_dcm("lvlh", "eci")
    with pytest.raises(ValueError, match="jd_utc"):
        frames.frame_dcm("ecef", "eci")
