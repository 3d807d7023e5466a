"""Time scales against astropy (offline, its bundled leap-second table): TAI-UTC and TT-UTC on both
sides of leap seconds, calendar dates to JD, decimal years, TLE epochs and precision-preserving
arithmetic. Tolerance: 1 microsecond for the scale offsets, 1e-9 day (86 us) for JD conversions.
"""
import numpy as np
import pytest
from astropy.utils import iers

iers.conf.auto_download = False
from astropy.time import Time, TimeDelta  # noqa: E402

from classhil.core import timescale  # noqa: E402

# astropy (through pyerfa) warns about "dubious years" past its leap-second horizon; so do we, silently.
pytestmark = pytest.mark.filterwarnings("ignore:ERFA function")

LEAP_EDGES = ["1972-06-30T23:59:59", "1972-07-01T00:00:01", "1998-12-31T23:59:59.5", "1999-01-01T00:00:00.5",
              "2008-12-31T23:59:59", "2009-01-01T00:00:00", "2015-06-30T23:59:58", "2015-07-01T00:00:00.1",
              "2016-12-31T23:59:59.9", "2017-01-01T00:00:00", "2024-02-29T12:00:00"]


def _sec(pair_a, pair_b):
    return ((pair_a[0] - pair_b[0]) + (pair_a[1] - pair_b[1])) * 86400.0


@pytest.mark.parametrize("iso", LEAP_EDGES)
def test_tai_and_tt_minus_utc_match_astropy(iso):
    t = Time(iso, scale="utc")
    utc = (t.jd1, t.jd2)
    ref_tai = (t.tai.jd1, t.tai.jd2)
    ref_tt = (t.tt.jd1, t.tt.jd2)
    assert abs(_sec(timescale.utc_to_tai(utc), ref_tai)) < 1e-6
    assert abs(_sec(timescale.utc_to_tt(utc), ref_tt)) < 1e-6
    assert timescale.tai_minus_utc(utc) == _leap_table_dat(t)


def _leap_table_dat(t):
    # astropy's own leap-second file (bundled; not ERFA's built-in table): the last entry not after t.
    table = iers.LeapSeconds.auto_open()
    ymd = t.ymdhms
    key = ymd.year * 12 + ymd.month
    rows = [row for row in table if row["year"] * 12 + row["month"] <= key]
    return float(rows[-1]["tai_utc"])


def test_leap_second_2016_is_one_tai_second():
    # 2016-12-31T23:59:60 exists: one UTC "day-second" across midnight spans 2 SI seconds of TAI.
    a = timescale.jd_from_utc(2016, 12, 31, 23, 59, 59.0)
    b = timescale.jd_from_utc(2017, 1, 1, 0, 0, 0.0)
    leap = timescale.jd_from_utc(2016, 12, 31, 23, 59, 60.5)
    assert abs(_sec(timescale.utc_to_tai(b), timescale.utc_to_tai(a)) - 2.0) < 1e-6
    ref = Time("2016-12-31T23:59:60.5", scale="utc")
    assert abs(_sec(timescale.utc_to_tai(leap), (ref.tai.jd1, ref.tai.jd2))) < 1e-6
    assert timescale.tai_minus_utc(a) == 36.0 and timescale.tai_minus_utc(b) == 37.0


def test_calendar_to_jd_matches_astropy():
    rng = np.random.default_rng(7)
    for _ in range(50):
        y, mo, d = int(rng.integers(1960, 2060)), int(rng.integers(1, 13)), int(rng.integers(1, 29))
        h, mi, s = int(rng.integers(0, 24)), int(rng.integers(0, 60)), float(rng.uniform(0, 59.999))
        ours = timescale.jd_from_utc(y, mo, d, h, mi, s)
        ref = Time(f"{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:09.6f}", scale="utc")
        assert abs(_sec(ours, (ref.jd1, ref.jd2))) < 1e-4


def test_ut1_uses_dut1():
    utc = timescale.jd_from_utc(2020, 3, 1, 0, 0, 0.0)
    assert abs(_sec(timescale.utc_to_ut1(utc, -0.2), utc) + 0.2) < 1e-6


@pytest.mark.parametrize("iso", ["1985-04-12T06:00:00", "2005-12-31T23:59:59.5", "2016-12-31T23:59:59.9",
                                 "2017-01-01T00:00:00.2", "2021-08-03T17:45:00"])
def test_ut1_matches_astropy_with_its_bundled_eop(iso):
    # astropy's UT1 from its bundled IERS table (offline); ours from the same dUT1 as the optional EOP.
    # Across a leap second dUT1 jumps by 1 s, which eraUtcut1 handles like astropy: 1 us.
    t = Time(iso, scale="utc")
    ours = timescale.utc_to_ut1((t.jd1, t.jd2), float(t.delta_ut1_utc))
    assert abs(_sec(ours, (t.ut1.jd1, t.ut1.jd2))) < 1e-6


def test_decimal_year_matches_astropy():
    for iso in ("2000-01-01T00:00:00", "2020-07-02T12:00:00", "2023-12-31T23:00:00", "2024-03-01T06:00:00"):
        t = Time(iso, scale="utc")
        assert abs(timescale.decimal_year((t.jd1, t.jd2)) - t.decimalyear) < 1e-9


def test_tle_epoch():
    # 1 Jan 2000 12:00 is J2000.0's UTC date; two-digit year 57 is 1957, 56 is 2056.
    j = timescale.jd_from_tle_epoch(0, 1.5)
    assert abs(sum(j) - 2451545.0) < 1e-12
    assert abs(sum(timescale.jd_from_tle_epoch(57, 1.0)) - Time("1957-01-01", scale="utc").jd) < 1e-9
    assert abs(sum(timescale.jd_from_tle_epoch(56, 366.25)) - Time("2056-12-31T06:00:00", scale="utc").jd) < 1e-9
    with pytest.raises(ValueError, match="TLE epoch"):
        timescale.jd_from_tle_epoch(21, 366.5)   # 2021 has 365 days
    with pytest.raises(ValueError, match="TLE epoch"):
        timescale.jd_from_tle_epoch(100, 1.0)


def test_add_seconds_keeps_precision():
    j = timescale.jd_from_utc(2025, 5, 5, 5, 5, 5.0)
    k = j
    for _ in range(200_00):
        k = timescale.jd_add_seconds(k, 0.005)       # 100 s in 5 ms steps
    ref = Time(j[0], j[1], format="jd", scale="tai") + TimeDelta(100.0, format="sec")
    assert abs(_sec(k, (ref.jd1, ref.jd2))) < 2e-6
    k = timescale.jd_add_seconds(j, -3.5 * 86400.0)
    assert abs(_sec(k, j) + 3.5 * 86400.0) < 1e-6


def test_bad_calendar_date_raises():
    with pytest.raises(ValueError, match="out of range"):
        timescale.jd_from_utc(2020, 13, 1)
    with pytest.raises(ValueError, match="out of range"):
        timescale.jd_from_utc(2020, 2, 30)
    with pytest.raises(ValueError, match="jd_utc"):
        timescale.utc_to_tt((float("inf"), 0.0))
