"""The [helmholtz] section: the Helmholtz cage the satellite sits in (a [[devices]] link of role helmholtz,
firmware/helmholtz), emitted as classrt's flat helmholtz.* keys (rt_core/app/cage.h).

    [helmholtz]
    cage_axes = "+y-x+z"            # or "identity", or [[...], [...], [...]]: rows = the cage's x, y, z axes
                                    # in body axes; the setpoint classrt sends is B_cage = cage_axes B_b
    k_ut_per_a = [200, 250, 300]    # or k_t_per_a (T/A): B_cage = K i + B_offset, a 3x3 (or its diagonal)
    b_offset_ut = [20.1, -3.2, 41.7]  # ambient field in cage axes, uT

K and b_offset_ut come together or not at all: given, classrt uploads them (HELMHOLTZ_CAL) whenever the board is
configured (at open, after its HELLO, after a reopen); not given, the board keeps the calibration in its EEPROM.
The same checks as classrt's (rt_core/app/cage.c): a rotation to ROT_TOL, a K the board can invert (the
firmware's own fw_hh_inv3, through classhil._fwlib), and with a helmholtz link the setpoint period
sim.dt_s x rt.truth_every within the board's watchdog (FW_HH_WD_TIMEOUT_MS) less CAGE_MARGIN_MS.
"""
from __future__ import annotations

import re

import numpy as np

from .._cffi import load
from .schema import ConfigError, Field, Section, register_section

ROT_TOL = 1e-4          # rt_core/app/cage.c ROT_TOL: |C C^T - I| per element and |det C - 1|
CAGE_MARGIN_MS = 10     # rt_core/app/cage.h CRT_CAGE_MARGIN_MS: kept below the board's watchdog
_AXES = re.compile(r"^([+-][xyz])([+-][xyz])([+-][xyz])$")
_MAT3 = Field("cage_axes", "mat3")


def setpoint_max_ms():
    """The longest HELMHOLTZ_SETPOINT period a helmholtz link allows: the firmware's watchdog less the margin."""
    _, lib = load("_fwlib")
    return lib.FW_HH_WD_TIMEOUT_MS - CAGE_MARGIN_MS


def cage_from_body(v, key="helmholtz.cage_axes"):
    """The 3x3 rotation (numpy) of a cage_axes value, or ConfigError naming key."""
    if isinstance(v, str):
        if v == "identity":
            return np.eye(3)
        m = _AXES.match(v)
        if not m:
            raise ConfigError(key, f'got {v!r} (expected "identity", a signed axis string such as "+y-x+z": the '
                              "body axis along each of the cage's x, y, z, or a 3x3 matrix)")
        C = np.zeros((3, 3))
        for row, ax in enumerate(m.groups()):
            C[row, "xyz".index(ax[1])] = 1.0 if ax[0] == "+" else -1.0
    else:
        C = np.array(_MAT3.check(key, v))
    if not (np.abs(C @ C.T - np.eye(3)).max() <= ROT_TOL and abs(np.linalg.det(C) - 1.0) <= ROT_TOL):
        raise ConfigError(key, f"not a rotation: the rows (the cage's x, y, z axes in body axes) must be "
                          f"orthonormal to {ROT_TOL:g} and right-handed (det +1); got {C.tolist()}")
    return C


def _board_can_invert(K):
    """The firmware's own test (fw_hh_inv3 in firmware/lib/helmholtz, float32), so a K the board would refuse
    (and then keep its old one without a word) is refused here."""
    ffi, lib = load("_fwlib")
    a, inv = ffi.new("float[9]", [float(x) for x in np.ravel(K)]), ffi.new("float[9]")
    return lib.fw_hh_inv3(a, inv) == lib.FW_HH_OK


def _given(v):
    return [k for k, x in v.items() if x is not None]


def _check_watchdog(ctx):
    dt = ctx.values["sim"]["dt_s"]
    te = ctx.values.get("rt", {}).get("truth_every") or 1    # classrt's default: every step
    lim = setpoint_max_ms()
    period_ms = dt * te * 1e3
    if period_ms > lim + 1e-9:
        too_long_step = dt * 1e3 > lim + 1e-9
        need = (f"sim.dt_s <= {lim / 1e3:g} s" if too_long_step else
                f"rt.truth_every <= {int(lim / (dt * 1e3) + 1e-9)} at sim.dt_s = {dt:g} s")
        raise ConfigError("sim.dt_s" if too_long_step else "rt.truth_every",
                          f"HELMHOLTZ_SETPOINT every sim.dt_s x rt.truth_every = {dt:g} s x {te} = {period_ms:g} ms; "
                          f"a helmholtz [[devices]] link needs at most {lim} ms (the cage board's watchdog switches "
                          f"the coils off after {lim + CAGE_MARGIN_MS} ms without a setpoint): needs {need}")


def _emit(v, ctx):
    has_link = any(d["role"] == "helmholtz" for d in ctx.values.get("devices", []))
    given = _given(v)
    if given and not has_link:
        raise ConfigError(f"helmholtz.{given[0]}", "[helmholtz] describes the cage of a [[devices]] link with "
                          'role = "helmholtz", and there is none')
    if has_link:
        _check_watchdog(ctx)
    out = []
    if v["cage_axes"] is not None:
        out.append(("helmholtz.cage_from_body", [float(x) for x in cage_from_body(v["cage_axes"]).ravel()]))
    kname = "k_t_per_a" if v["k_t_per_a"] is not None else "k_ut_per_a"
    K = v[kname]
    if (K is None) != (v["b_offset_ut"] is None):
        missing = "b_offset_ut" if K is not None else "k_t_per_a or k_ut_per_a"
        raise ConfigError(f"helmholtz.{kname if K is not None else 'b_offset_ut'}",
                          f"needs helmholtz.{missing} too (the board's calibration HELMHOLTZ_CAL replaces both K "
                          "and the offset); give neither to keep the calibration stored on the board")
    if K is not None:
        K_t = np.array(K) / (1e6 if kname == "k_ut_per_a" else 1.0)
        if not _board_can_invert(K_t):
            raise ConfigError(f"helmholtz.{kname}", "singular: the board computes the coil currents "
                              "i = K^-1 (B - B_offset), so K must be invertible (|det K| > 1e-6 x the product of "
                              f"its row norms); got {np.array(K).tolist()}")
        out.append(("helmholtz.k_t_per_a", [float(x) for x in K_t.ravel()]))
        out.append(("helmholtz.b_offset_t", [x / 1e6 for x in v["b_offset_ut"]]))
    return out


HELMHOLTZ = register_section(Section("helmholtz", [
    Field("cage_axes", "any", "", None,
          doc='the cage\'s x, y, z axes in body axes (the rows of cage_from_body): "identity" (default), a signed '
              'axis string such as "+y-x+z", or a 3x3 rotation; the setpoint is B_cage = cage_axes B_b'),
    Field("k_t_per_a", "mat3", "T/A", None, doc="coil constants K: B_cage = K i + B_offset (3x3 or its diagonal)"),
    Field("k_ut_per_a", "mat3", "uT/A", None, doc="K in uT/A, the unit a lab measures it in (instead of k_t_per_a)"),
    Field("b_offset_ut", "vec", "uT", None, n=3, doc="ambient field in the cage with zero current, cage axes"),
], emit=_emit, order=215, exclusive=[["k_t_per_a", "k_ut_per_a"]],
    doc="the Helmholtz cage of a [[devices]] link of role helmholtz: orientation and calibration"))
