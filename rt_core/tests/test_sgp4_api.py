"""classhil.core.Tle / SGP4Error: the Python wrapper's contract (shapes, copies, errors, epoch).
Accuracy is tested in test_sgp4_vallado.py and test_sgp4_property.py."""
import numpy as np
import pytest
from sgp4.api import Satrec

import classhil.core as core
from classhil.core import SGP4Error, Tle

L1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927"
L2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"
# SGP4-VER.TLE's 33334 (checksum edited): perturbed eccentricity error 3 at epoch
E1 = "1 33334U 78066F   06174.85818871  .00000620  00000-0  10000-3 0  6809"
E2 = "2 33334  68.4714 236.1303 5602877 123.7484 302.5767  0.00001000 67521"
# SGP4-VER.TLE's 29141: decays (error 6) at 440 min
D1 = "1 29141U 85108AA  06170.26783845  .99999999  00000-0  13519-0 0   718"
D2 = "2 29141  82.4288 273.4882 0015848 277.2124  83.9133 15.93343074  6828"


def test_lazy_exports():
    assert core.Tle is Tle and core.SGP4Error is SGP4Error
    assert issubclass(SGP4Error, RuntimeError)


def test_propagate_matches_propagate_many_and_reference():
    tle = Tle(L1, L2)
    ts = np.array([-100.0, 0.0, 12.5, 1440.0])
    r, v, code = tle.propagate_many(ts)
    assert r.shape == v.shape == (4, 3) and code.shape == (4,) and not code.any()
    ref = Satrec.twoline2rv(L1, L2)
    for k, t in enumerate(ts):
        rk, vk = tle.propagate(t)
        assert rk.shape == vk.shape == (3,)
        assert np.array_equal(rk, r[k]) and np.array_equal(vk, v[k])
        _, rr, vv = ref.sgp4_tsince(float(t))
        assert np.abs(rk - rr).max() < 1e-6 and np.abs(vk - vv).max() < 1e-9


def test_propagate_many_inputs():
    tle = Tle(L1, L2)
    base = np.linspace(0, 100, 11)
    r_ref, _, _ = tle.propagate_many(base)
    r_list, _, _ = tle.propagate_many(list(base))
    r_strided, _, _ = tle.propagate_many(np.linspace(0, 100, 21)[::2])
    r_int, _, _ = tle.propagate_many(np.arange(0, 101, 10))
    assert np.array_equal(r_ref, r_list) and np.array_equal(r_ref, r_strided) and np.array_equal(r_ref, r_int)
    r0, v0, c0 = tle.propagate_many(np.array([]))
    assert r0.shape == (0, 3) and v0.shape == (0, 3) and c0.shape == (0,)
    with pytest.raises(ValueError, match="1-D"):
        tle.propagate_many(np.zeros((2, 2)))


def test_results_are_copies():
    tle = Tle(L1, L2)
    r1, _ = tle.propagate(0.0)
    keep = r1.copy()
    tle.propagate(500.0)
    assert np.array_equal(r1, keep)


def test_epoch_fields():
    tle = Tle(L1, L2)
    assert tle.epoch_jd == tle.epoch_jd1 + tle.epoch_jd2
    assert tle.epoch_jd1 == 2454729.5  # 2008-09-20 and tle.epoch_jd2 == 0.51782528
    assert "25544" in repr(tle)


def test_error_at_epoch_and_codes():
    tle = Tle(E1, E2, check_checksum=False)
    assert tle.init_error == 3 and tle.deep_space
    with pytest.raises(SGP4Error) as e:
        tle.propagate(0.0)
    assert e.value.code == 3 and "perturbed eccentricity" in str(e.value) and "tsince = 0.0" in str(e.value)
    r, v, code = tle.propagate_many(np.array([0.0, 0.0]))
    assert code.tolist() == [3, 3] and np.isnan(r).all() and np.isnan(v).all()


def test_decay_keeps_state_and_raises():
    tle = Tle(D1, D2)
    r, _, code = tle.propagate_many(np.array([0.0, 440.0]))
    assert code.tolist() == [0, 6]
    assert np.isfinite(r).all() and np.linalg.norm(r[1]) < 6378.135  # below the surface, as Vallado
    with pytest.raises(SGP4Error) as e:
        tle.propagate(440.0)
    assert e.value.code == 6 and "decayed" in str(e.value)


def test_opsmode_a_near_earth_is_identical():
    """opsmode only changes deep-space terms (sidereal time, Lyddane node wrap)."""
    ts = np.linspace(-1000, 1000, 7)
    assert np.array_equal(Tle(L1, L2, opsmode="a").propagate_many(ts)[0], Tle(L1, L2).propagate_many(ts)[0])
