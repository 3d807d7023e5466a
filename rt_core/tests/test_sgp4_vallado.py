"""SGP4/SDP4 against Vallado's verification output tcppver.out (AIAA 2006-6753), shipped with
python-sgp4 together with its input SGP4-VER.TLE.

Every data row must agree within 2e-7 km and 2e-7 km/s (the file prints 8 and 9 decimals), each
satellite's output must stop at the same row as the file (Vallado's testcpp stops at the first
error), and the errors must be the ones python-sgp4's own verification lists, in the same order.
The verification file was produced with opsmode 'i' (improved); 'a' differs at the Lyddane branch
of 23599 (ARIANE 42P+3, the "AcTan()" case of the paper), which test_opsmode_a_differs checks.
"""
import os

import numpy as np
import pytest
import sgp4

from classhil.core import SGP4Error, Tle

DATA = os.path.dirname(sgp4.__file__)
TOL_KM = 2e-7
TOL_KMS = 2e-7
# python-sgp4's tests.py (test_satrec_against_tcppver_*): the errors met while regenerating the file
EXPECTED_ERRORS = [1, 1, 6, 6, 4, 3, 6]


def _verification_cases():
    """(line1, line2[:69], start, stop, step) for each satellite of SGP4-VER.TLE."""
    lines = open(os.path.join(DATA, "SGP4-VER.TLE"), encoding="ascii").read().splitlines()
    cases, it = [], iter(lines)
    for line1 in it:
        if not line1.startswith("1"):
            continue
        line2 = next(it)
        start, stop, step = (float(f) for f in line2[69:].split())
        cases.append((line1, line2[:69], start, stop, step))
    return cases


def _reference_blocks():
    """Satellite numbers and, for each, its 7-float rows (t, r, v) from tcppver.out, in file order
    (a satellite may appear twice: 20413 is run over two time spans)."""
    text = open(os.path.join(DATA, "tcppver.out"), encoding="ascii").read().replace("\r", "")
    blocks, order = [], []
    for line in text.splitlines():
        f = line.split()
        if len(f) == 2 and f[1] == "xx":
            order.append(int(f[0]))
            blocks.append([])
        elif f:
            blocks[-1].append([float(x) for x in f[:7]])
    return order, blocks


def _times(start, stop, step):
    """The times testcpp prints: 0, then start..stop by step (no duplicate 0), then stop if missed."""
    ts, t = [0.0], start
    while t <= stop:
        if not (t == start == 0.0):
            ts.append(t)
        t += step
    if t - stop < step - 1e-6:
        ts.append(stop)
    return np.array(ts)


CASES = _verification_cases()
ORDER, BLOCKS = _reference_blocks()


def test_files_line_up():
    assert len(CASES) == len(ORDER) == 33
    for (line1, *_), num in zip(CASES, ORDER):
        assert int(line1[2:7]) == num


def test_every_row_and_error_matches_tcppver():
    errors, worst_r, worst_v, nrows = [], 0.0, 0.0, 0
    previous = None
    for (line1, line2, start, stop, step), num, block in zip(CASES, ORDER, BLOCKS):
        tle = Tle(line1, line2, opsmode="i", check_checksum=False)
        ts = _times(start, stop, step)
        r, v, code = tle.propagate_many(ts)
        bad = np.flatnonzero(code)
        n_ok = bad[0] if bad.size else len(ts)
        ref = np.array(block)
        if n_ok == 0:
            # error at epoch: testcpp printed the previous satellite's state at t = 0
            assert len(ref) == 1 and np.allclose(ref[0, 1:], previous[1:], atol=1e-8), num
        else:
            assert len(ref) == n_ok, f"{num}: {len(ref)} rows in tcppver.out, {n_ok} propagated"
            assert np.allclose(ref[:, 0], ts[:n_ok], rtol=0, atol=5e-9), num  # printed to 8 decimals
            dr = np.abs(r[:n_ok] - ref[:, 1:4]).max()
            dv = np.abs(v[:n_ok] - ref[:, 4:7]).max()
            assert dr <= TOL_KM and dv <= TOL_KMS, f"{num}: dr {dr:.3g} km, dv {dv:.3g} km/s"
            worst_r, worst_v = max(worst_r, dr), max(worst_v, dv)
            nrows += n_ok
            previous = ref[-1]
        if bad.size:
            errors.append(int(code[bad[0]]))
    assert errors == EXPECTED_ERRORS
    assert nrows == 700 - 33 - 1  # every data row but the copied one
    print(f"\ntcppver.out: {nrows} rows, max |dr| {worst_r:.3g} km, max |dv| {worst_v:.3g} km/s")


def test_error_rows_raise_with_code():
    """The first failing time of each erroring satellite raises SGP4Error with the same code."""
    seen = []
    for line1, line2, start, stop, step in CASES:
        tle = Tle(line1, line2, check_checksum=False)
        ts = _times(start, stop, step)
        _, _, code = tle.propagate_many(ts)
        bad = np.flatnonzero(code)
        if not bad.size:
            continue
        with pytest.raises(SGP4Error) as e:
            tle.propagate(ts[bad[0]])
        assert e.value.code == code[bad[0]]
        seen.append(e.value.code)
    assert seen == EXPECTED_ERRORS


def test_same_error_rows_as_python_sgp4():
    """Codes at every verification time equal python-sgp4's (the C++ of Vallado's 2020 release)."""
    from sgp4.api import Satrec
    for line1, line2, start, stop, step in CASES:
        tle = Tle(line1, line2, check_checksum=False)
        ref = Satrec.twoline2rv(line1, line2)
        ts = np.concatenate([_times(start, stop, step), np.linspace(start, stop + 3 * step, 50)])
        _, _, code = tle.propagate_many(ts)
        expected = [ref.sgp4_tsince(float(t))[0] for t in ts]
        assert code.tolist() == expected, line1[2:7]


def test_strict_parser_rejects_only_the_edited_lines():
    """SGP4-VER.TLE has five hand-edited lines whose checksum digit is wrong; all others pass."""
    rejected = []
    for line1, line2, *_ in CASES:
        try:
            Tle(line1, line2)
        except ValueError as e:
            assert "(checksum)" in str(e) and "column 69" in str(e), str(e)
            rejected.append(line1[2:7])
    assert rejected == ["33333", "33334", "33335"]


def test_opsmode_a_differs():
    """AFSPC mode wraps the node in the Lyddane branch; 23599 crosses it (the paper's AcTan case)."""
    k = ORDER.index(23599)
    line1, line2, start, stop, step = CASES[k]
    ts = _times(start, stop, step)
    ri, _, _ = Tle(line1, line2, opsmode="i").propagate_many(ts)
    ra, _, _ = Tle(line1, line2, opsmode="a").propagate_many(ts)
    ref = np.array(BLOCKS[k])[:, 1:4]
    assert np.abs(ri - ref).max() <= TOL_KM
    assert np.abs(ra - ref).max() > 1e-3


def test_opsmode_a_matches_python_sgp4_pure_python():
    """AFSPC mode (1970-based sidereal time, node wrapping) against python-sgp4's pure-Python
    propagator, which keeps the 'a' branch of the 2006 code: every verification time, 1e-6 km,
    same error codes."""
    from sgp4.earth_gravity import wgs72
    from sgp4.io import twoline2rv
    from sgp4.propagation import sgp4 as sgp4_python
    worst = 0.0
    for line1, line2, start, stop, step in CASES:
        tle = Tle(line1, line2, opsmode="a", check_checksum=False)
        ref = twoline2rv(line1, line2, wgs72, opsmode="a")
        ts = _times(start, stop, step)
        r, _, code = tle.propagate_many(ts)
        for k, t in enumerate(ts):
            rr, _ = sgp4_python(ref, float(t))
            assert code[k] == ref.error, (line1[2:7], t)
            if code[k] == 0:
                worst = max(worst, np.abs(r[k] - np.array(rr)).max())
    assert worst <= 1e-6
    print(f"\nopsmode 'a' vs python-sgp4 (pure Python): max |dr| {worst:.3g} km")
