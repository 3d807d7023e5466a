"""TLE parser (chl_tle_parse through classhil.core.Tle): every bad field is reported by name with
its line and columns; good lines give the fields python-sgp4 reads (an independent parser)."""
import re

import numpy as np
import pytest
from sgp4.api import Satrec

from classhil.core import Tle

# ISS (ZARYA), the CelesTrak/Wikipedia example element set
L1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927"
L2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"


def _checksum(line):
    return sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68]) % 10


def put(line, col, text, fix_checksum=True):
    """Writes text at 1-based column col, then recomputes the checksum digit."""
    s = line[:col - 1] + text + line[col - 1 + len(text):]
    if fix_checksum:
        s = s[:68] + str(_checksum(s))
    return s


def test_valid_tle_fields_match_python_sgp4():
    t = Tle(L1, L2)
    ref = Satrec.twoline2rv(L1, L2)
    assert t.satnum == ref.satnum == 25544
    assert t.epoch_jd1 == ref.jdsatepoch
    assert t.epoch_jd2 == ref.jdsatepochF  # python-sgp4 rounds the fraction to the TLE's 8 digits
    assert t.epoch_year == 2008 and t.epoch_day == 264.51782528
    assert t.bstar == ref.bstar and t.ecc == ref.ecco
    assert np.radians(t.incl_deg) == pytest.approx(ref.inclo, rel=1e-15)
    assert t.mean_motion_revday == 15.72125391
    assert t.ndot_revday2 == -0.00002182 and t.nddot_revday3 == 0.0
    assert t.classification == "U" and t.intldesg == "98067A"
    assert t.element_number == 292 and t.rev_number == 56353
    assert not t.deep_space and t.init_error == 0


@pytest.mark.filterwarnings("ignore:ERFA function")  # 2056 is past the leap-second table
def test_epoch_against_calendar():
    """epoch_jd against the Julian date of the calendar date (astropy, an independent reference)."""
    from astropy.time import Time, TimeDelta
    cases = {("57", "001.00000000"): Time("1957-01-01T00:00:00", scale="utc"),
             ("56", "366.50000000"): Time("2056-12-31T12:00:00", scale="utc"),  # 2056 is a leap year
             ("00", "060.25000000"): Time("2000-02-29T06:00:00", scale="utc"),
             ("08", "264.51782528"): Time("2008-01-01T00:00:00", scale="utc")
             + TimeDelta(263.51782528, format="jd")}
    for (yy, day), ref in cases.items():
        t = Tle(put(put(L1, 19, yy, False), 21, day), L2)
        assert abs((t.epoch_jd1 - ref.jd1) + (t.epoch_jd2 - ref.jd2)) * 86400 < 1e-6, (yy, day)
        assert t.epoch_jd1 % 1 == 0.5 and 0 <= t.epoch_jd2 < 1


def test_line_endings_and_trailing_blanks_accepted():
    t = Tle(L1 + "\r\n", L2 + "   \n")
    assert t.satnum == 25544


def test_alpha5_satellite_number():
    from sgp4.alpha5 import from_alpha5  # python-sgp4's decoder, the reference
    for a5, num in (("A0001", 100001), ("H9999", 179999), ("J0000", 180000), ("P1234", 231234),
                    ("Z9999", 339999)):
        t = Tle(put(L1, 3, a5), put(L2, 3, a5))
        assert t.satnum == num == from_alpha5(a5)
    with pytest.raises(ValueError, match=r"columns 3-7 \(satellite number\).*I or O"):
        Tle(put(L1, 3, "I0001"), put(L2, 3, "I0001"))


# (which line, column, replacement, expected pieces of the message)
BAD_FIELDS = [
    (1, 1, "2", ["line 1, column 1 (line number)"]),
    (2, 1, "1", ["line 2, column 1 (line number)"]),
    (1, 2, "x", ["line 1, column 2 (separator)"]),
    (2, 17, "0", ["line 2, column 17 (separator)"]),
    (1, 3, "2554x", ["line 1, columns 3-7 (satellite number)"]),
    (2, 3, "25545", ["line 2, columns 3-7 (satellite number)", "differs"]),
    (1, 8, "X", ["line 1, column 8 (classification)"]),
    (1, 19, "x8", ["line 1, columns 19-20 (epoch year)"]),
    (1, 21, "367.51782528", ["line 1, columns 21-32 (epoch day)", "outside 1..366"]),
    (1, 21, "366.51782528", ["line 1, columns 21-32 (epoch day)"]),  # 2008 is leap: this one is fine
    (1, 21, "000.51782528", ["line 1, columns 21-32 (epoch day)", "outside"]),
    (1, 21, "264.5178x528", ["line 1, columns 21-32 (epoch day)"]),
    (1, 34, "-..0002182", ["line 1, columns 34-43 (first derivative of mean motion)"]),
    (1, 45, " 0000a-0", ["line 1, columns 45-52 (second derivative of mean motion)"]),
    (1, 54, "-11606x4", ["line 1, columns 54-61 (bstar)", "exponent"]),
    (1, 54, "*11606-4", ["line 1, columns 54-61 (bstar)", "sign"]),
    (1, 63, "X", ["line 1, column 63 (ephemeris type)"]),
    (1, 65, " 2x2", ["line 1, columns 65-68 (element set number)"]),
    (2, 9, "181.0000", ["line 2, columns 9-16 (inclination)", "outside 0..180"]),
    (2, 9, " 51.64x6", ["line 2, columns 9-16 (inclination)"]),
    (2, 18, "360.0001", ["line 2, columns 18-25 (right ascension of ascending node)", "outside"]),
    (2, 27, "00067-3", ["line 2, columns 27-33 (eccentricity)"]),
    (2, 35, "400.0000", ["line 2, columns 35-42 (argument of perigee)", "outside"]),
    (2, 44, "3x5.0288", ["line 2, columns 44-51 (mean anomaly)"]),
    (2, 53, " 0.00000000", ["line 2, columns 53-63 (mean motion)", "positive"]),
    (2, 53, "15.7212539a", ["line 2, columns 53-63 (mean motion)"]),
    (2, 64, "5635x", ["line 2, columns 64-68 (revolution number)"]),
    (1, 17, "\t", ["line 1, column 17 (character)", "0x09"]),
]


@pytest.mark.parametrize("which, col, text, pieces", BAD_FIELDS,
                         ids=[f"L{w}c{c}" + ("_" + p[0].split("(")[1][:-1].replace(" ", "_")) for w, c, _, p in
                              BAD_FIELDS])
def test_bad_field_is_named(which, col, text, pieces):
    l1, l2 = (put(L1, col, text), L2) if which == 1 else (L1, put(L2, col, text))
    if text == "366.51782528":
        assert Tle(l1, l2).epoch_day == 366.51782528
        return
    with pytest.raises(ValueError) as e:
        Tle(l1, l2)
    for p in pieces:
        assert p in str(e.value), str(e.value)


def test_checksum_named_with_values():
    bad = L1[:68] + str((int(L1[68]) + 1) % 10)
    with pytest.raises(ValueError, match=r"line 1, column 69 \(checksum\): found 8, computed 7"):
        Tle(bad, L2)
    with pytest.raises(ValueError, match=r"line 2, column 69 \(checksum\): 'x' is not a digit"):
        Tle(L1, L2[:68] + "x")
    assert Tle(bad, L2, check_checksum=False).satnum == 25544


def test_length_named():
    with pytest.raises(ValueError, match=r"line 1, columns 1-69 \(line length\): 60 columns, expected 69"):
        Tle(L1[:60], L2)
    with pytest.raises(ValueError, match=r"line 2, columns 1-69 \(line length\): 70 columns"):
        Tle(L1, L2 + "0")
    with pytest.raises(ValueError, match=r"line 2.*line length"):
        Tle(L1, "")


def test_non_ascii_and_types():
    with pytest.raises(ValueError, match=r"line 2, column 10: non-ASCII"):
        Tle(L1, L2[:9] + "é" + L2[10:])
    with pytest.raises(TypeError):
        Tle(None, L2)
    with pytest.raises(ValueError, match="opsmode"):
        Tle(L1, L2, opsmode="x")


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=400, deadline=None, database=None)
@given(which=st.sampled_from([1, 2]), col=st.integers(1, 75),
       text=st.text(st.characters(min_codepoint=0, max_codepoint=127), min_size=1, max_size=6),
       fix=st.booleans())
def test_mutated_lines_never_crash(which, col, text, fix):
    """Any edit of a valid TLE either parses to in-range fields or raises ValueError naming a line."""
    line = L1 if which == 1 else L2
    edited = (line[:col - 1] + text + line[col - 1 + len(text):])
    if fix and len(edited) >= 69:
        edited = edited[:68] + str(_checksum(edited)) + edited[69:]
    l1, l2 = (edited, L2) if which == 1 else (L1, edited)
    try:
        t = Tle(l1, l2)
    except ValueError as e:
        assert re.match(r"TLE: line [12], columns? \d+(-\d+)? \([a-z0-9 ]+\): .+", str(e)), str(e)
        return
    assert 0 <= t.incl_deg <= 180 and 0 <= t.ecc < 1 and t.mean_motion_revday > 0
    assert 0 <= t.raan_deg <= 360 and 0 <= t.argp_deg <= 360 and 0 <= t.mean_anomaly_deg <= 360
    assert 1 <= t.epoch_day < 367
