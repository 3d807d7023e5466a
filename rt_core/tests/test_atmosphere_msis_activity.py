"""NRLMSISE-00 as the simulation's activity-following atmosphere (chl_atm_density_geodetic with
CHL_ATM_NRLMSISE00): density follows solar and geomagnetic activity, the chl_atm_t fields reach the
model, and misuse gives explicit errors. Absolute values are checked in test_atmosphere_msis_pymsis.py
and test_atmosphere_msis_reference.py; here the physics trends are tied to pymsis as well.
"""
import math

import numpy as np
import pymsis
import pytest

from classhil.core import atmosphere
from classhil.core.timescale import ffi, lib

JD = (2460481.5, 0.25)               # 2024-06-20 06:00 UTC (day 172 of a leap year)
DATE = np.datetime64("2024-06-20T06:00:00")
LAT, LON = 30.0, 45.0


def test_density_at_400_km_rises_with_f107():
    f = np.linspace(70.0, 250.0, 10)
    rho = np.array([atmosphere.density_geodetic(JD, LAT, LON, 400.0, f107=x, f107a=x, ap=4.0) for x in f])
    assert np.all(np.diff(rho) > 0), rho
    ratio = rho[-1] / rho[0]
    ref = pymsis.calculate([DATE] * 2, [LON] * 2, [LAT] * 2, [400.0] * 2, [70.0, 250.0], [70.0, 250.0],
                           [[4.0] * 7] * 2, version=0)[:, 0]
    print(f"rho(400 km): F10.7 70 -> 250 sfu: x{ratio:.2f} (pymsis x{ref[1] / ref[0]:.2f})")
    assert ratio == pytest.approx(ref[1] / ref[0], rel=1e-4)
    assert 5.0 < ratio < 30.0   # solar minimum to maximum: over an order of magnitude at 400 km


@pytest.mark.parametrize("alt_km", [200.0, 400.0, 800.0])
def test_daily_flux_and_ap_each_raise_the_density(alt_km):
    base = atmosphere.density_geodetic(JD, LAT, LON, alt_km, f107=150.0, f107a=150.0, ap=4.0)
    hot_day = atmosphere.density_geodetic(JD, LAT, LON, alt_km, f107=200.0, f107a=150.0, ap=4.0)
    storm = atmosphere.density_geodetic(JD, LAT, LON, alt_km, f107=150.0, f107a=150.0, ap=100.0)
    assert hot_day > base and storm > 1.2 * base, (base, hot_day, storm)


def test_ap_history_reaches_the_model_through_chl_atm_t():
    hist = [20.0, 80.0, 60.0, 40.0, 30.0, 25.0, 15.0]
    rho = atmosphere.density_geodetic(JD, LAT, LON, 450.0, f107=180.0, f107a=160.0, ap=20.0, ap_hist=hist)
    direct = atmosphere.nrlmsise00(172, 21600.0, 450.0, LAT, LON, f107=180.0, f107a=160.0, ap=20.0,
                                   ap_array=hist)
    assert rho == direct["rho"]
    daily = atmosphere.density_geodetic(JD, LAT, LON, 450.0, f107=180.0, f107a=160.0, ap=20.0)
    assert abs(rho / daily - 1.0) > 1e-3   # the storm-time history is not the daily index


def test_unset_flux_means_150_sfu():
    a = ffi.new("chl_atm_t *", {"model": lib.CHL_ATM_NRLMSISE00, "ap": 4.0})   # f107 = f107a = 0
    jd = ffi.new("chl_jd_t *", {"jd1": JD[0], "jd2": JD[1]})[0]
    lat, lon = math.radians(LAT), math.radians(LON)
    got = lib.chl_atm_density_geodetic(a, jd, lat, lon, 400e3, ffi.NULL, ffi.NULL)
    assert got == atmosphere.density_geodetic(JD, LAT, LON, 400.0, f107=150.0, f107a=150.0, ap=4.0)
    assert got == lib.chl_atm_nrlmsise00(a, jd, lat, lon, 400e3)


def test_other_models_are_unchanged_through_density_geodetic():
    for model in ("exponential", "harris_priester"):
        for h in (150.0, 400.0, 900.0):
            assert atmosphere.density_geodetic(JD, LAT, LON, h, model=model) == atmosphere.density(h, model=model)


def test_misuse_is_explicit():
    a = ffi.new("chl_atm_t *", {"model": lib.CHL_ATM_NRLMSISE00, "f107": 150.0, "f107a": 150.0})
    r = ffi.new("double[3]", [7e6, 0.0, 0.0])
    # the date-less entry point cannot run NRLMSISE-00: NaN, never a made-up density
    assert math.isnan(lib.chl_atm_density(a, r, r, 400e3))
    bad = ffi.new("chl_jd_t *", {"jd1": -1e8, "jd2": 0.0})[0]   # before ERFA's calendar range
    assert math.isnan(lib.chl_atm_nrlmsise00(a, bad, 0.0, 0.0, 400e3))
    assert math.isnan(lib.chl_atm_nrlmsise00(ffi.NULL, ffi.new("chl_jd_t *", {"jd1": JD[0]})[0], 0.0, 0.0, 4e5))
    with pytest.raises(ValueError, match="model: 'nrlmsise00' needs the date"):
        atmosphere.density(400.0, model="nrlmsise00")
    with pytest.raises(ValueError, match="model: unknown"):
        atmosphere.density_geodetic(JD, 0.0, 0.0, 400.0, model="jacchia")
    with pytest.raises(ValueError, match="ap_hist"):
        atmosphere.density_geodetic(JD, 0.0, 0.0, 400.0, ap_hist=[4.0] * 6)
    with pytest.raises(ValueError, match="f107a"):
        atmosphere.density_geodetic(JD, 0.0, 0.0, 400.0, f107a=float("nan"))
    with pytest.raises(ValueError, match="switches"):
        atmosphere.nrlmsise00(172, 0.0, 400.0, 0.0, 0.0, switches=[1] * 23)


def test_extreme_inputs_give_finite_positive_values():
    """Outside the model's fitted range (below ground, far above 1000 km, poles, longitudes past
    +-180, zero flux, Ap 400) the C code still returns finite densities and temperatures."""
    for alt in (-5.0, 0.0, 32.5, 62.5, 72.5, 120.0, 1000.0, 5000.0, 1e5):
        for lat, lon in ((-90.0, -540.0), (0.0, 0.0), (90.0, 359.9)):
            for f107, ap, hist in ((0.0, 0.0, None), (400.0, 400.0, None), (150.0, 4.0, [400.0] * 7)):
                out = atmosphere.nrlmsise00(366, 86399.0, alt, lat, lon, f107=f107, f107a=max(f107, 60.0), ap=ap,
                                            ap_array=hist)
                assert math.isfinite(out["rho"]) and out["rho"] > 0.0, (alt, lat, lon, f107, ap, out)
                assert math.isfinite(out["T"]) and out["T"] > 0.0, (alt, lat, lon, f107, ap, out)
