"""The [helmholtz] section (classhil/config/helmholtz_sections.py): what it emits for classrt (rt_core/app/cage.c
reads helmholtz.cage_from_body, helmholtz.k_t_per_a, helmholtz.b_offset_t), and each error naming its key.

References: the unit conversion (uT -> T: 1e-6), signed-axis strings written out by hand, the firmware's own
inversion routine (fw_hh_inv3 through classhil._fwlib) and constants (FW_HH_WD_TIMEOUT_MS), and classrt's source
for the constants both sides must share (read from rt_core/app/cage.[ch])."""
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "rt_core" / "tests"))
from _sim_common import base_config  # noqa: E402

from classhil import config  # noqa: E402
from classhil._cffi import load  # noqa: E402
from classhil.config import helmholtz_sections as hs  # noqa: E402


def doc(cage=None, role="helmholtz", **sections):
    d = base_config(**sections)
    d["devices"] = [{"name": "cage", "port": "/dev/ttyACM2", "role": role}]
    if cage is not None:
        d["helmholtz"] = cage
    return d


def flat(d):
    """The helmholtz.* keys of the flat text, parsed back (the flat form is TOML)."""
    import tomllib
    return tomllib.loads(config.to_flat(d)).get("helmholtz", {})


def err(d):
    with pytest.raises(config.ConfigError) as e:
        config.to_flat(d)
    return e.value


def test_no_section_emits_nothing_and_classrt_keeps_its_defaults():
    assert flat(doc()) == {}


@pytest.mark.parametrize("axes,rows", [
    ("identity", [[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
    ("+y-x+z", [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]),      # cage x = body +y, cage y = body -x
    ("-x-y+z", [[-1, 0, 0], [0, -1, 0], [0, 0, 1]]),
    ("+z+x+y", [[0, 0, 1], [1, 0, 0], [0, 1, 0]]),
    ([1, -1, -1], [[1, 0, 0], [0, -1, 0], [0, 0, -1]]),  # the diagonal form of a mat3
])
def test_cage_axes_forms(axes, rows):
    got = flat(doc({"cage_axes": axes}))
    assert got == {"cage_from_body": [float(x) for r in rows for x in r]}


def test_a_general_rotation_is_emitted_row_major_and_rotates_the_field():
    a = np.radians(40.0)
    C = np.array([[np.cos(a), np.sin(a), 0.0], [-np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    got = np.array(flat(doc({"cage_axes": C.tolist()}))["cage_from_body"]).reshape(3, 3)
    assert np.array_equal(got, C)
    b_body = np.array([20e-6, -5e-6, 40e-6])
    # the rows are the cage's axes in body axes: component i of B_cage is the body field along cage axis i
    assert got @ b_body == pytest.approx([C[i] @ b_body for i in range(3)], abs=1e-18)


def test_calibration_in_ut_per_a_and_t_per_a():
    K_ut = [[200.0, 1.0, 0.0], [0.5, 250.0, 2.0], [0.0, -1.0, 300.0]]
    got = flat(doc({"k_ut_per_a": K_ut, "b_offset_ut": [-12.5, 30.0, 41.0]}))
    assert got["k_t_per_a"] == pytest.approx([x * 1e-6 for r in K_ut for x in r], rel=1e-15)
    assert got["b_offset_t"] == pytest.approx([-12.5e-6, 30e-6, 41e-6], rel=1e-15)
    got = flat(doc({"k_t_per_a": [2e-4, 2.5e-4, 3e-4], "b_offset_ut": [0, 0, 0]}))     # diagonal form
    assert got["k_t_per_a"] == [2e-4, 0.0, 0.0, 0.0, 2.5e-4, 0.0, 0.0, 0.0, 3e-4]
    assert got["b_offset_t"] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("cage,key,why", [
    ({"cage_axes": [[1, 0, 0], [0, 1, 0], [0, 0, 1.01]]}, "helmholtz.cage_axes", "not a rotation"),
    ({"cage_axes": "+y+x+z"}, "helmholtz.cage_axes", "right-handed"),          # a reflection: det -1
    ({"cage_axes": "+x+x+z"}, "helmholtz.cage_axes", "not a rotation"),
    ({"cage_axes": "y,x,z"}, "helmholtz.cage_axes", "signed axis string"),
    ({"cage_axes": [1, 2]}, "helmholtz.cage_axes", "9 row-major numbers"),
    ({"k_t_per_a": [[2e-4, 0, 0], [4e-4, 0, 0], [0, 0, 3e-4]], "b_offset_ut": [0, 0, 0]}, "helmholtz.k_t_per_a",
     "singular"),
    ({"k_ut_per_a": [[100, 200, 0], [200, 400, 0], [0, 0, 300]], "b_offset_ut": [0, 0, 0]}, "helmholtz.k_ut_per_a",
     "singular"),
    ({"k_ut_per_a": [200, 250, 300]}, "helmholtz.k_ut_per_a", "needs helmholtz.b_offset_ut"),
    ({"b_offset_ut": [1, 2, 3]}, "helmholtz.b_offset_ut", "needs helmholtz.k_t_per_a or k_ut_per_a"),
    ({"k_ut_per_a": [200, 250, 300], "k_t_per_a": [2e-4, 2.5e-4, 3e-4], "b_offset_ut": [0, 0, 0]},
     "helmholtz.k_ut_per_a", "give only one of k_t_per_a, k_ut_per_a"),
    ({"b_offset_ut": [1, 2]}, "helmholtz.b_offset_ut", "array of 3 numbers"),
    ({"gain": 2}, "helmholtz.gain", "unknown key"),
])
def test_errors_name_the_key(cage, key, why):
    e = err(doc(cage))
    assert e.key == key and why in str(e), str(e)


def test_the_section_needs_a_helmholtz_link():
    e = err(doc({"cage_axes": "identity"}, role="sensor_emulator"))
    assert e.key == "helmholtz.cage_axes" and 'role = "helmholtz"' in str(e), str(e)


def test_the_singular_test_is_the_firmwares():
    """Nearly dependent rows: refused exactly when the board's fw_hh_inv3 refuses (|det| <= 1e-6 x row norms)."""
    ffi, lib = load("_fwlib")
    for eps, ok in [(1e-3, True), (1e-7, False)]:
        K = [[1.0, 0.0, 0.0], [1.0, eps, 0.0], [0.0, 0.0, 1.0]]
        inv = ffi.new("float[9]")
        assert (lib.fw_hh_inv3(ffi.new("float[9]", [x for r in K for x in r]), inv) == 0) == ok
        d = doc({"k_ut_per_a": [[x * 200 for x in r] for r in K], "b_offset_ut": [0, 0, 0]})
        if ok:
            config.to_flat(d)
        else:
            assert err(d).key == "helmholtz.k_ut_per_a"


def test_setpoint_rate_against_the_cage_watchdog():
    e = err(doc(sim={"dt_s": 0.05}))
    assert e.key == "sim.dt_s" and "needs sim.dt_s <= 0.04 s" in str(e) and "50 ms" in str(e), str(e)
    e = err(doc(rt={"truth_every": 9}))          # 9 x 5 ms
    assert e.key == "rt.truth_every" and "needs rt.truth_every <= 8 at sim.dt_s = 0.005 s" in str(e), str(e)
    config.to_flat(doc(rt={"truth_every": 8}))    # exactly 40 ms
    config.to_flat(doc(sim={"dt_s": 0.04}))
    d = base_config(sim={"dt_s": 0.05})            # no helmholtz link: no rule
    config.to_flat(d)


def test_constants_are_classrts_and_the_firmwares():
    h = (ROOT / "rt_core/app/cage.h").read_text()
    c = (ROOT / "rt_core/app/cage.c").read_text()
    assert int(re.search(r"#define CRT_CAGE_MARGIN_MS (\d+)", h).group(1)) == hs.CAGE_MARGIN_MS
    assert float(re.search(r"#define ROT_TOL (\S+)", c).group(1)) == hs.ROT_TOL
    ffi, lib = load("_fwlib")
    cal = ffi.new("fw_hh_cal_t *")
    lib.fw_hh_cal_default(cal)
    assert cal.wd_timeout_ms == lib.FW_HH_WD_TIMEOUT_MS == 50     # the board's default is the constant used
    assert hs.setpoint_max_ms() == 40
