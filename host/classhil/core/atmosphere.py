"""Atmospheric density and the co-rotating wind (rt_core/src/atmosphere.c through cffi).
Altitudes and positions in km, density in kg/m^3 (SI), velocities in km/s."""
import numpy as np

from .timescale import ffi, lib

__all__ = ["density", "relative_velocity", "MODELS"]

MODELS = {"exponential": lib.CHL_ATM_EXPONENTIAL, "harris_priester": lib.CHL_ATM_HARRIS_PRIESTER}


def _dptr(a):
    return ffi.cast("double *", ffi.from_buffer(a))


def density(alt_km, model="exponential", r_eci_km=None, r_sun_km=None, n=4, f107=0.0):
    """Density (kg/m^3) at altitude(s) alt_km. Harris-Priester orients its bulge from r_eci_km and
    r_sun_km (each (3,) or (N, 3)); without them it returns the mean of its min and max tables."""
    if model not in MODELS:
        raise ValueError(f"model: unknown atmosphere model {model!r}; expected one of {sorted(MODELS)}")
    a = ffi.new("chl_atm_t *", {"model": MODELS[model], "f107": float(f107), "hp_n": int(n)})
    alt = np.asarray(alt_km, dtype=float)
    flat = alt.ravel()
    geo = r_eci_km is not None and r_sun_km is not None
    if geo:
        r = np.ascontiguousarray(np.broadcast_to(np.asarray(r_eci_km, float) * 1000.0, (flat.size, 3)))
        s = np.ascontiguousarray(np.broadcast_to(np.asarray(r_sun_km, float) * 1000.0, (flat.size, 3)))
    out = np.empty(flat.size)
    for i in range(flat.size):
        out[i] = lib.chl_atm_density(a, _dptr(r[i]) if geo else ffi.NULL, _dptr(s[i]) if geo else ffi.NULL,
                                     flat[i] * 1000.0)
    return float(out[0]) if alt.ndim == 0 else out.reshape(alt.shape)


def relative_velocity(r_eci_km, v_eci_km_s):
    """v_rel = v - omega_E x r, the velocity relative to the co-rotating atmosphere (km/s)."""
    r = np.ascontiguousarray(np.asarray(r_eci_km, float) * 1000.0)
    v = np.ascontiguousarray(np.asarray(v_eci_km_s, float) * 1000.0)
    if r.shape != (3,) or v.shape != (3,):
        raise ValueError("r_eci_km, v_eci_km_s: expected shape (3,)")
    out = np.empty(3)
    lib.chl_atm_vrel(_dptr(r), _dptr(v), _dptr(out))
    return out / 1000.0
