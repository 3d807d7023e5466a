"""NRLMSISE-00 (rt_core/src/nrlmsise00.c) against pymsis (version=0: NRL's Fortran NRLMSISE-00).

pymsis runs the Fortran in REAL*4 and passes its inputs as float32, so every input here is first
rounded to float32 (then both models see the same numbers) and the dates are whole seconds. What
remains is the Fortran's single-precision arithmetic: measured over these grids, total mass density
agrees to 2.3e-5 relative and temperature to 3.8e-6. Species number densities agree to 1.1e-4 (Ar,
the steepest profile: at 1000 km its density is exp(-40) of the boundary value, and a REAL*4
exponent of 40 carries ~40 * 6e-8 relative error per step). Tolerances: mass density 1e-4,
temperature 2e-5, species 5e-4 (the brief asked 1e-3 for density and temperature).
"""
import numpy as np
import pymsis
import pytest

from classhil.core import atmosphere

RHO_TOL, T_TOL, SPECIES_TOL = 1e-4, 2e-5, 5e-4
# pymsis output columns -> our keys
PYMSIS_COLS = {"rho": 0, "N2": 1, "O2": 2, "O": 3, "He": 4, "H": 5, "Ar": 6, "N": 7, "anomalous_O": 8, "T": 10}
SEASON_DOYS = [20, 80, 172, 266, 355]   # winter, equinoxes, solstices


def _f32(x):
    return np.asarray(x, dtype=np.float32).astype(float)


def _grid(n, seed):
    """n points: altitudes 100..1000 km, the whole globe, seasons and random days, any UT,
    F10.7 and F10.7a 70..250 sfu, Ap 0..100."""
    rng = np.random.default_rng(seed)
    doy = np.where(np.arange(n) % 2 == 0, np.array(SEASON_DOYS)[np.arange(n) % 5], rng.integers(1, 366, n))
    g = dict(doy=doy, sec=rng.integers(0, 86400, n).astype(float),
             alt=_f32(np.concatenate([np.linspace(100.0, 1000.0, n // 2), rng.uniform(100.0, 1000.0, n - n // 2)])),
             lat=_f32(rng.uniform(-90.0, 90.0, n)), lon=_f32(rng.uniform(-180.0, 180.0, n)),
             f107=_f32(rng.uniform(70.0, 250.0, n)), f107a=_f32(rng.uniform(70.0, 250.0, n)),
             ap=_f32(rng.uniform(0.0, 100.0, n)))
    g["dates"] = (np.datetime64("2015-01-01T00:00:00") + (g["doy"] - 1).astype("timedelta64[D]")
                  + g["sec"].astype(int).astype("timedelta64[s]"))
    return g


def _pymsis(g, aps, **options):
    return pymsis.calculate(g["dates"], g["lon"], g["lat"], g["alt"], g["f107"], g["f107a"], aps, version=0,
                            **options)


def _ours(g, i, ap_array=None, switches=None):
    return atmosphere.nrlmsise00(int(g["doy"][i]), g["sec"][i], g["alt"][i], g["lat"][i], g["lon"][i],
                                 f107=g["f107"][i], f107a=g["f107a"][i], ap=g["ap"][i], ap_array=ap_array,
                                 switches=switches)


def _max_rel(g, ref, ap_arrays=None, switches=None, keys=("rho", "T")):
    worst = {k: 0.0 for k in keys}
    for i in range(len(g["alt"])):
        out = _ours(g, i, None if ap_arrays is None else ap_arrays[i], switches)
        for k in keys:
            r = ref[i, PYMSIS_COLS[k]]
            if k in ("rho", "T") or r > 1.0:   # species below 1 m^-3 are float32 noise in the Fortran
                worst[k] = max(worst[k], float(abs(out[k] / r - 1.0)))
    return worst


def test_daily_ap_grid_matches_pymsis():
    g = _grid(400, seed=7)
    ref = _pymsis(g, np.repeat(g["ap"][:, None], 7, axis=1))
    worst = _max_rel(g, ref, keys=tuple(PYMSIS_COLS))
    print("NRLMSISE-00 vs pymsis, 400 points, daily Ap: max relative difference", worst)
    assert worst["rho"] < RHO_TOL and worst["T"] < T_TOL, worst
    assert max(v for k, v in worst.items() if k not in ("rho", "T")) < SPECIES_TOL, worst


def test_storm_time_ap_history_matches_pymsis():
    g = _grid(200, seed=11)
    rng = np.random.default_rng(12)
    aps = _f32(rng.uniform(0.0, 100.0, (200, 7)))
    aps[:, 0] = g["ap"]
    ref = _pymsis(g, aps, geomagnetic_activity=-1)
    worst = _max_rel(g, ref, ap_arrays=aps)
    print("NRLMSISE-00 vs pymsis, 200 points, ap history (switch 9 = -1):", worst)
    assert worst["rho"] < RHO_TOL and worst["T"] < T_TOL, worst


@pytest.mark.parametrize("option,index", [("f107", 1), ("diurnal", 7), ("all_ut_effects", 10),
                                          ("geomagnetic_activity", 9)])
def test_switches_match_pymsis_options(option, index):
    """pymsis option k is the model's switch k+1; turning one off must change the same terms."""
    g = _grid(40, seed=3 + index)
    ref = _pymsis(g, np.repeat(g["ap"][:, None], 7, axis=1), **{option: 0})
    switches = [1] * 24
    switches[index] = 0
    worst = _max_rel(g, ref, switches=switches)
    assert worst["rho"] < RHO_TOL and worst["T"] < T_TOL, (option, worst)


def test_below_100_km_matches_pymsis():
    """The lower atmosphere (GTD7's DENSM branch and the 62.5..72.5 km blend), 0..100 km."""
    alts = _f32(np.linspace(0.0, 100.0, 41))
    n = alts.size
    g = dict(doy=np.full(n, 80), sec=np.full(n, 21600.0), alt=alts, lat=np.full(n, 45.0), lon=np.full(n, 30.0),
             f107=np.full(n, 120.0), f107a=np.full(n, 130.0), ap=np.full(n, 10.0))
    g["dates"] = np.full(n, np.datetime64("2015-03-21T06:00:00"))
    ref = _pymsis(g, np.full((n, 7), 10.0))
    worst = _max_rel(g, ref)
    assert worst["rho"] < RHO_TOL and worst["T"] < T_TOL, worst


def test_density_geodetic_takes_day_ut_and_local_time_from_the_date():
    """chl_atm_density_geodetic (what the simulation calls): UTC Julian date -> day of year, UT and
    local solar time UT + lon/15, GTD7D mass density."""
    g = _grid(60, seed=21)
    ref = _pymsis(g, np.repeat(g["ap"][:, None], 7, axis=1))
    unix_s = (g["dates"] - np.datetime64("1970-01-01T00:00:00")).astype("timedelta64[s]").astype(float)
    worst = 0.0
    for i in range(60):
        days, frac = divmod(unix_s[i], 86400.0)
        jd = (2440587.5 + days, frac / 86400.0)
        rho = atmosphere.density_geodetic(jd, g["lat"][i], g["lon"][i], g["alt"][i], f107=g["f107"][i],
                                          f107a=g["f107a"][i], ap=g["ap"][i])
        worst = max(worst, abs(rho / ref[i, 0] - 1.0))
    assert worst < RHO_TOL, worst
