"""IGRF against the official IAGA material shipped in rt_core/data/igrf/.

- The IAGA/BGS IGRF-14 check values (geocentric X, Y, Z) within 0.01 nT.
- The coefficients at each 5-year epoch equal the official .SHC columns, between epochs they are the
  linear interpolation, and after the last main-field epoch they follow the secular variation to
  the end of the model (the .SHC file's last column), for IGRF-13 and IGRF-14.
"""
import json

import numpy as np
import pytest

from classhil.core import igrf_coefficients, igrf_geocentric
from classhil.paths import RT_CORE_DIR

DATA = RT_CORE_DIR / "data" / "igrf"
CHECK_TOL_NT = 0.01


def read_official_shc(path):
    """Independent minimal reader of an IAGA .SHC file: (times, g[t][n][m], h[t][n][m])."""
    rows = [ln.split() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    times = np.array([float(x) for x in rows[1]])
    g = np.zeros((len(times), 14, 14))
    h = np.zeros_like(g)
    seen = set()
    for r in rows[2:]:
        n, m = int(r[0]), int(r[1])
        vals = np.array([float(x) for x in r[2:]])
        if m < 0 or (n, m) in seen:  # second "n m" row (or "n -m") is h
            h[:, n, abs(m)] = vals
        else:
            g[:, n, m] = vals
            seen.add((n, m))
    return times, g, h


def test_iaga_igrf14_check_values():
    cases = json.loads((DATA / "iaga_igrf14_check_values.json").read_text())["cases"]
    assert len(cases) >= 12
    errs = []
    for c in cases:
        got = igrf_geocentric("igrf14", c["year"], c["r_km"], c["colat_deg"], c["lon_deg"])
        errs.append(np.abs(np.array(got) - c["xyz_nT"]).max())
    print(f"IAGA IGRF-14 check values: max |error| = {max(errs):.4f} nT over {len(cases)} cases")
    assert max(errs) <= CHECK_TOL_NT


@pytest.mark.parametrize("model,fname", [("igrf13", "IGRF13.SHC"), ("igrf14", "IGRF14.SHC")])
def test_coefficients_follow_official_file(model, fname):
    times, g, h = read_official_shc(DATA / fname)
    # every column, including the last one (the SV-extrapolated field at the model's end)
    for k, t in enumerate(times):
        gc, hc = igrf_coefficients(model, t)
        assert np.abs(gc - g[k]).max() < 1e-9 and np.abs(hc - h[k]).max() < 1e-9, t
    # interior of every interval, including the SV interval after the last main-field epoch
    rng = np.random.default_rng(7)
    for k in range(len(times) - 1):
        f = rng.uniform()
        t = times[k] + f * (times[k + 1] - times[k])
        gc, hc = igrf_coefficients(model, t)
        ge = g[k] + f * (g[k + 1] - g[k])
        he = h[k] + f * (h[k + 1] - h[k])
        assert np.abs(gc - ge).max() < 1e-8 and np.abs(hc - he).max() < 1e-8, t


@pytest.mark.parametrize("model,fname", [("igrf13", "IGRF13.SHC"), ("igrf14", "IGRF14.SHC")])
def test_secular_variation_only_to_degree_8(model, fname):
    times, g, _ = read_official_shc(DATA / fname)
    g_last, _ = igrf_coefficients(model, times[-2])
    g_mid, _ = igrf_coefficients(model, 0.5 * (times[-2] + times[-1]))
    sv = (g_mid - g_last) / (0.5 * (times[-1] - times[-2]))
    assert np.abs(sv[9:]).max() == 0.0          # degrees 9..13 constant after the last epoch
    assert np.abs(sv[1:9]).max() > 1.0          # degrees 1..8 move (g10 by several nT/yr)
