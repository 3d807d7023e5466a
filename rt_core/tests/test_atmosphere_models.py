"""Atmosphere: Vallado's exponential model (Table 8-4) and Harris-Priester (Montenbruck & Gill,
Table 3.8, mean solar activity), against the published tables and NRLMSISE-00 / MSIS 2 (pymsis).

pymsis band: the mean-activity Harris-Priester table stands for F10.7 ~ 150 sfu. Against pymsis at
F10.7 = F10.7a = 150, Ap = 15 over random places and local times at 300..600 km, its ratio measured
0.73..1.77 (NRLMSISE-00) and 0.84..1.96 (MSIS 2.0) with medians 1.03 and 1.17. We require every ratio
inside [1/2.2, 2.2] and the median inside [0.8, 1.35]: Harris-Priester has no latitude, season or
geomagnetic terms, and those alone move MSIS by tens of per cent at these heights.
"""
import numpy as np
import pytest

from classhil.core import atmosphere, frames, sun

# Vallado, Fundamentals of Astrodynamics and Applications, 4th ed., Table 8-4 (h0 km, rho0 kg/m^3, H km)
VALLADO = [(0, 1.225, 7.249), (25, 3.899e-2, 6.349), (30, 1.774e-2, 6.682), (40, 3.972e-3, 7.554),
           (50, 1.057e-3, 8.382), (60, 3.206e-4, 7.714), (70, 8.770e-5, 6.549), (80, 1.905e-5, 5.799),
           (90, 3.396e-6, 5.382), (100, 5.297e-7, 5.877), (110, 9.661e-8, 7.263), (120, 2.438e-8, 9.473),
           (130, 8.484e-9, 12.636), (140, 3.845e-9, 16.149), (150, 2.070e-9, 22.523), (180, 5.464e-10, 29.740),
           (200, 2.789e-10, 37.105), (250, 7.248e-11, 45.546), (300, 2.418e-11, 53.628), (350, 9.518e-12, 53.298),
           (400, 3.725e-12, 58.515), (450, 1.585e-12, 60.828), (500, 6.967e-13, 63.822), (600, 1.454e-13, 71.835),
           (700, 3.614e-14, 88.667), (800, 1.170e-14, 124.64), (900, 5.245e-15, 181.05), (1000, 3.019e-15, 268.00)]

# Montenbruck & Gill, Satellite Orbits, Table 3.8: selected rows (h km, rho_min, rho_max in g/km^3)
MG_ROWS = [(100, 497400.0, 497400.0), (150, 2122.0, 2215.0), (200, 255.7, 316.2), (300, 17.08, 35.26),
           (400, 2.249, 7.492), (500, 0.3916, 2.042), (600, 0.08070, 0.6390), (800, 0.007069, 0.08059),
           (1000, 0.001150, 0.01810)]


def test_exponential_equals_table_at_each_base():
    for h0, rho0, _ in VALLADO:
        assert atmosphere.density(float(h0)) == pytest.approx(rho0, rel=1e-14)


def test_exponential_follows_each_band_and_is_continuous():
    for (h0, rho0, H), (h1, rho1, _) in zip(VALLADO, VALLADO[1:]):
        mid = 0.5 * (h0 + h1)
        assert atmosphere.density(mid) == pytest.approx(rho0 * np.exp(-(mid - h0) / H), rel=1e-13)
        below, above = atmosphere.density(h1 - 1e-9), atmosphere.density(float(h1))
        # the published scale heights join the published densities to their 4-digit rounding:
        # 0.14 % at 25 km, < 0.01 % at every other boundary
        assert abs(below / above - 1.0) < (1.5e-3 if h1 == 25 else 1e-4), h1
    assert atmosphere.density(1200.0) == pytest.approx(3.019e-15 * np.exp(-200.0 / 268.0), rel=1e-13)
    alts = np.linspace(0.0, 1500.0, 3001)
    assert np.all(np.diff(atmosphere.density(alts)) < 0)


def _bulge_geometry(psi_deg, r_km=7000.0):
    """A satellite at angle psi from the bulge apex (the Sun's RA + 30 deg, same declination)."""
    r_sun = np.array([1.0e8, 0.0, 0.0])
    apex = np.radians(30.0)
    ang = apex + np.radians(psi_deg)
    return r_km * np.array([np.cos(ang), np.sin(ang), 0.0]), r_sun


@pytest.mark.parametrize("h,rho_min,rho_max", MG_ROWS)
def test_harris_priester_reproduces_the_published_table(h, rho_min, rho_max):
    r_apex, r_sun = _bulge_geometry(0.0)
    r_anti, _ = _bulge_geometry(180.0)
    for n in (2, 4, 6):
        assert atmosphere.density(h, "harris_priester", r_apex, r_sun, n=n) == pytest.approx(rho_max * 1e-12, rel=1e-12)
        assert atmosphere.density(h, "harris_priester", r_anti, r_sun, n=n) == pytest.approx(rho_min * 1e-12, rel=1e-9)
    # 90 deg from the apex: cos^n(45 deg) = 2^(-n/2)
    r_side, _ = _bulge_geometry(90.0)
    n = 6
    expect = rho_min + (rho_max - rho_min) * 0.5 ** (n / 2)
    assert atmosphere.density(h, "harris_priester", r_side, r_sun, n=n) == pytest.approx(expect * 1e-12, rel=1e-12)


def test_harris_priester_interpolates_exponentially_between_rows():
    r, r_sun = _bulge_geometry(180.0)        # antapex: pure rho_min
    h0, h1, m0, m1 = 300.0, 320.0, 17.08, 10.99
    H = (h1 - h0) / np.log(m0 / m1)
    for h in (301.0, 310.0, 319.9):
        assert atmosphere.density(h, "harris_priester", r, r_sun) == pytest.approx(m0 * np.exp(-(h - h0) / H) * 1e-12, rel=1e-12)
    # below 100 km the model hands over to the exponential table; continuous above 1000 km
    assert atmosphere.density(80.0, "harris_priester", r, r_sun) == atmosphere.density(80.0)
    top = atmosphere.density(1000.0, "harris_priester", r, r_sun)
    assert atmosphere.density(1000.0 + 1e-9, "harris_priester", r, r_sun) == pytest.approx(top, rel=1e-9)


def test_harris_priester_against_pymsis():
    import pymsis  # host[dev] installs it
    jd = (2459000.5, 0.3)                     # 2020-05-31 07:12 UTC
    date = np.datetime64("2020-05-31T07:12:00")
    r_sun = sun.sun_eci(jd)
    rng = np.random.default_rng(42)
    lat, lon, alt = rng.uniform(-60, 60, 120), rng.uniform(-180, 180, 120), rng.uniform(300, 600, 120)
    r_eci = frames.ecef_to_eci(jd, frames.geodetic_to_ecef(lat, lon, alt))
    hp = np.array([atmosphere.density(a, "harris_priester", r, r_sun, n=4) for a, r in zip(alt, r_eci)])
    for version in (0, 2):
        ms = pymsis.calculate(np.full(120, date), lon, lat, alt, f107s=np.full(120, 150.0), f107as=np.full(120, 150.0),
                              aps=np.full((120, 7), 15.0), version=version)[:, 0]
        ratio = hp / ms
        print(f"Harris-Priester / MSIS v{version} at 300-600 km: median {np.median(ratio):.2f}, "
              f"range {ratio.min():.2f}..{ratio.max():.2f}")
        assert np.all((ratio > 1 / 2.2) & (ratio < 2.2))
        assert 0.8 < np.median(ratio) < 1.35


def test_relative_velocity_removes_corotation():
    w = 7.292115e-5
    r = np.array([7000.0, 0.0, 0.0])
    v = np.array([0.0, 7.546, 0.0])
    assert np.allclose(atmosphere.relative_velocity(r, v), [0.0, 7.546 - w * 7000.0, 0.0], atol=1e-15)
    rng = np.random.default_rng(8)
    for _ in range(10):
        r, v = rng.normal(size=3) * 7000.0, rng.normal(size=3) * 7.0
        assert np.allclose(atmosphere.relative_velocity(r, v), v - np.cross([0.0, 0.0, w], r), atol=1e-15)


def test_bad_model_name_is_named():
    with pytest.raises(ValueError, match="model"):
        atmosphere.density(400.0, "jacchia")
