"""IGRF against an independent implementation: ppigrf (pure Python, K. Laundal), within 0.1 nT.

IGRF-14 uses ppigrf's bundled IGRF14.shc (numerically identical to the official file: checked here).
ppigrf's bundled IGRF13.shc is NOT the official IGRF-13 (it differs by up to 0.3 nT in the
coefficients), so the official IGRF13.SHC is rewritten into ppigrf's format (ppigrf.read_shc expects
the h rows as "n -m"; the IAGA file repeats "n m") and passed to ppigrf as its coeff_fn.

ppigrf interpolates the coefficients linearly in calendar time between the epochs (1 January of each
epoch year); IGRF interpolates linearly in decimal year. The reference date given to ppigrf is the
instant at the same fraction of the same 5-year interval, so both interpolate to the same point.
"""
import datetime as dt
import math

import numpy as np
import ppigrf
import pytest

from classhil.core import igrf_geocentric, igrf_geodetic
from classhil.paths import RT_CORE_DIR

DATA = RT_CORE_DIR / "data" / "igrf"
TOL_NT = 0.1
N_POINTS = 300
SPANS = {"igrf13": (1900.0, 2025.0), "igrf14": (1900.0, 2030.0)}


def official_to_ppigrf(src, dst):
    """Rewrite an IAGA .SHC (h rows repeat "n m") in ppigrf's convention (h rows "n -m")."""
    lines = [ln for ln in src.read_text().splitlines() if ln.strip()]
    body = [ln.split() for ln in lines if not ln.startswith("#")]
    out = [ln for ln in lines if ln.startswith("#")] + [" ".join(body[0]), " ".join(body[1])]
    seen = set()
    for f in body[2:]:
        n, m = int(f[0]), int(f[1])
        if m > 0 and (n, m) in seen:
            m = -m
        seen.add((n, m))
        out.append(" ".join([str(n), str(m)] + f[2:]))
    dst.write_text("\n".join(out) + "\n")
    return dst


@pytest.fixture(scope="module")
def coeff_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("shc")
    return {"igrf13": str(official_to_ppigrf(DATA / "IGRF13.SHC", d / "IGRF13_official.shc")),
            "igrf14": str(official_to_ppigrf(DATA / "IGRF14.SHC", d / "IGRF14_official.shc"))}


def ppigrf_date(year):
    """The datetime at which ppigrf's time interpolation equals IGRF's decimal-year interpolation."""
    k = min(int((year - 1900.0) // 5), 25)
    t0 = 1900 + 5 * k
    d0, d1 = dt.datetime(t0, 1, 1), dt.datetime(t0 + 5, 1, 1)
    return d0 + (d1 - d0) * ((year - t0) / 5.0)


def random_dates(model, rng):
    a, b = SPANS[model]
    years = rng.uniform(a, b, N_POINTS)
    years[:3] = [a, b, 2020.0]  # the ends and an epoch
    return years


def test_conversion_matches_ppigrf_format(coeff_files):
    """The rewritten official IGRF-14 file reads, in ppigrf, exactly as ppigrf's own IGRF14.shc."""
    g1, h1 = ppigrf.ppigrf.read_shc(coeff_files["igrf14"])
    g2, h2 = ppigrf.ppigrf.read_shc(ppigrf.ppigrf.shc_fn_igrf14)
    assert np.array_equal(g1.values, g2.values) and np.array_equal(h1.values, h2.values)
    g3, _ = ppigrf.ppigrf.read_shc(coeff_files["igrf13"])
    g4, _ = ppigrf.ppigrf.read_shc(ppigrf.ppigrf.shc_fn_igrf13)
    assert np.abs(g3.values - g4.values).max() > 0.05  # why the official IGRF-13 file is used


def _diag(a):
    return np.array([a[i, i] for i in range(a.shape[0])])


@pytest.mark.parametrize("model", ["igrf13", "igrf14"])
def test_geocentric_random_vs_ppigrf(model, coeff_files):
    rng = np.random.default_rng(20250 + int(model[-2:]))
    years = random_dates(model, rng)
    r = rng.uniform(6300.0, 6371.2 + 3000.0, N_POINTS)
    colat = rng.uniform(0.5, 179.5, N_POINTS)
    lon = rng.uniform(-180.0, 360.0, N_POINTS)
    x, y, z = igrf_geocentric(model, years, r, colat, lon)
    dates = [ppigrf_date(t) for t in years]
    br, bt, bp = ppigrf.igrf_gc(r, colat, lon, dates, coeff_fn=coeff_files[model])  # (dates, points)
    ref = np.stack([-_diag(bt), _diag(bp), -_diag(br)], axis=1)
    err = np.abs(np.stack([x, y, z], axis=1) - ref).max()
    print(f"{model} geocentric vs ppigrf: max |error| = {err:.2e} nT over {N_POINTS} points")
    assert err < TOL_NT


@pytest.mark.parametrize("model", ["igrf13", "igrf14"])
def test_geodetic_random_vs_ppigrf(model, coeff_files):
    rng = np.random.default_rng(30250 + int(model[-2:]))
    years = random_dates(model, rng)
    lat = rng.uniform(-89.5, 89.5, N_POINTS)
    lon = rng.uniform(-180.0, 180.0, N_POINTS)
    h = rng.uniform(-1.0, 2000.0, N_POINTS)
    n, e, d = igrf_geodetic(model, years, lat, lon, h)
    dates = [ppigrf_date(t) for t in years]
    be, bn, bu = ppigrf.igrf(lon, lat, h, dates, coeff_fn=coeff_files[model])
    ref = np.stack([_diag(bn), _diag(be), -_diag(bu)], axis=1)
    err = np.abs(np.stack([n, e, d], axis=1) - ref).max()
    print(f"{model} geodetic vs ppigrf: max |error| = {err:.2e} nT over {N_POINTS} points")
    assert err < TOL_NT


def test_scalar_matches_array():
    one = igrf_geodetic("igrf14", 2024.3, 40.1, -88.2, 550.0)
    many = igrf_geodetic("igrf14", [2024.3, 2024.3], [40.1, 40.1], -88.2, 550.0)
    assert all(isinstance(v, float) for v in one)
    assert [m[1] for m in many] == list(one)
    assert math.isfinite(one[0])


@pytest.mark.parametrize("colat", [0.0, 180.0])
def test_pole_is_the_limit_of_ppigrf(colat):
    """At the exact pole ppigrf divides by sin(theta); 1e-7 degree away it is fine, and our pole
    value (no division anywhere) must be its limit."""
    eps = 1e-7 if colat == 0.0 else -1e-7
    for lon in (0.0, 75.0, -140.0):
        got = np.array(igrf_geocentric("igrf14", 2027.5, 6771.0, colat, lon))
        br, bt, bp = ppigrf.igrf_gc(6771.0, colat + eps, lon, ppigrf_date(2027.5))
        ref = np.array([-bt.item(), bp.item(), -br.item()])
        assert np.abs(got - ref).max() < 1e-3
