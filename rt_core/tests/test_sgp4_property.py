"""Property test: classhil's SGP4/SDP4 against python-sgp4 (Satrec.twoline2rv, Vallado's C++) over
generated TLEs of every regime SGP4 distinguishes: LEO (full drag), low perigee (simplified drag),
MEO (deep space, no resonance), Molniya (12 h resonance), GEO (24 h resonance, Lyddane below
0.2 rad), high eccentricity. Both must agree within 1e-6 km (and 1e-9 km/s) at any time in the
sampled span (up to +-30 days), with the same error code at every time.
"""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sgp4.api import Satrec

from classhil.core import Tle

TOL_KM = 1e-6
TOL_KMS = 1e-9


def _checksum(line):
    return sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68]) % 10


def _exp_field(mantissa, exponent):
    """TLE "implied decimal" field: sign, 5 digits, exponent sign and digit (8 columns)."""
    sign = "-" if mantissa < 0 else " "
    esign = "-" if exponent < 0 else "+"
    return f"{sign}{abs(mantissa):05d}{esign}{abs(exponent)}"


def make_tle(satnum, yy, day, frac, ndot, nddot, bstar, incl, raan, ecc, argp, ma, n, rev):
    ndot_s = ("-" if ndot < 0 else " ") + f".{abs(ndot):08d}"
    line1 = (f"1 {satnum:05d}U 20001A   {yy:02d}{day:03d}.{frac:08d} {ndot_s} "
             f"{_exp_field(*nddot)} {_exp_field(*bstar)} 0  999")
    line2 = (f"2 {satnum:05d} {incl:8.4f} {raan:8.4f} {ecc:07d} {argp:8.4f} {ma:8.4f} "
             f"{n:11.8f}{rev:5d}")
    line1 += str(_checksum(line1))
    line2 += str(_checksum(line2))
    assert len(line1) == len(line2) == 69, (line1, line2)
    return line1, line2


def _angle(lo, hi):
    return st.integers(int(lo * 10000), int(hi * 10000)).map(lambda k: k / 10000)


# regime -> (mean motion rev/day, eccentricity digits, inclination deg)
REGIMES = {
    "leo": (st.floats(11.0, 16.4), st.integers(0, 500000), _angle(0, 180)),
    "low_perigee": (st.floats(15.9, 16.3), st.integers(0, 20000), _angle(20, 100)),
    "meo": (st.floats(1.7, 6.0), st.integers(0, 300000), _angle(0, 180)),
    "molniya": (st.floats(1.90, 2.11), st.integers(5000000, 7600000), _angle(55, 70)),
    "geo": (st.floats(0.85, 1.15), st.integers(0, 30000), _angle(0, 15)),
    "high_ecc": (st.floats(0.3, 8.0), st.integers(5000000, 9500000), _angle(0, 180)),
}


@st.composite
def tles(draw):
    regime = draw(st.sampled_from(sorted(REGIMES)))
    n_st, ecc_st, incl_st = REGIMES[regime]
    n = round(draw(n_st), 8)
    # strong drag (B* up to ~1) drives some orbits to errors 1 (mean e) and 6 (decay)
    bstar_exp = draw(st.integers(-6, -2) if regime != "low_perigee" else st.integers(-4, 0))
    return make_tle(
        satnum=draw(st.integers(1, 99999)),
        yy=draw(st.sampled_from([58, 80, 99, 0, 6, 15, 24, 26, 40])),
        day=draw(st.integers(1, 365)),
        frac=draw(st.integers(0, 99999999)),
        ndot=draw(st.integers(-99999, 99999)),
        nddot=(draw(st.integers(-99999, 99999)), draw(st.integers(-9, 0))),
        bstar=(draw(st.integers(-99999, 99999)), bstar_exp),
        incl=draw(incl_st), raan=draw(_angle(0, 359.9999)), ecc=draw(ecc_st),
        argp=draw(_angle(0, 359.9999)), ma=draw(_angle(0, 359.9999)), n=n,
        rev=draw(st.integers(0, 99999)),
    ), regime


@settings(max_examples=300, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=tles(), times=st.lists(st.floats(-43200.0, 43200.0), min_size=1, max_size=12))
def test_agrees_with_python_sgp4(case, times):
    (line1, line2), regime = case
    tle = Tle(line1, line2, opsmode="i")  # python-sgp4's Satrec runs Vallado's code in 'i' mode
    ref = Satrec.twoline2rv(line1, line2)
    ts = np.array([0.0] + sorted(times) + [1440.0, -1440.0, 10000.0])
    r, v, code = tle.propagate_many(ts)
    for k, t in enumerate(ts):
        e, rr, vv = ref.sgp4_tsince(float(t))
        assert code[k] == e, (regime, line1, line2, t)
        if e in (0, 6):
            assert np.abs(r[k] - rr).max() <= TOL_KM, (regime, line1, line2, t, r[k] - rr)
            assert np.abs(v[k] - vv).max() <= TOL_KMS, (regime, line1, line2, t, v[k] - vv)
        else:
            assert np.isnan(r[k]).all() and np.isnan(v[k]).all()


def test_generator_covers_every_regime():
    """The regimes above select the intended SGP4 branches: deep space, resonance, simplified drag."""
    # regime: (mean motion, eccentricity digits, inclination) -> (deep, irez, isimp)
    want = {"leo": ((15.5, 1000, 51.6), (0, 0, 0)),
            "low_perigee": ((16.2, 1000, 51.6), (0, 0, 1)),
            "meo": ((2.5, 100000, 55.0), (1, 0, 1)),
            "molniya": ((2.006, 7000000, 63.4), (1, 2, 1)),
            "geo": ((1.0027, 1000, 0.05), (1, 1, 1)),
            "high_ecc": ((2.2, 9000000, 20.0), (1, 0, 1))}
    for regime, ((n, ecc, incl), flags) in want.items():
        l1, l2 = make_tle(1, 24, 100, 5, 0, (0, 0), (10000, -4), incl, 10.0, ecc, 20.0, 30.0, n, 1)
        sat = Tle(l1, l2)._sat
        assert (sat.deep, sat.ds.irez, sat.isimp) == flags, regime
