#!/usr/bin/env python3
"""NRLMSISE-00 cost per evaluation: the C model (rt_core/src/nrlmsise00.c, one call per point) and
its ratio against pymsis version 0 (NRL's Fortran through f2py, vectorised over N points, the
reference implementation), measured in the same run (CPU time; the machine is shared).

Usage: bench_msis.py [PATH_TO_C_BENCH]   (default build/msis/bench_msis, built by `make bench`)
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
from benchlib import c_figures, per_item  # noqa: E402
N = 20000


def main(argv):
    import pymsis
    binary = Path(argv[0]) if argv else ROOT / "build" / "msis" / "bench_msis"
    c = c_figures(binary, 100000, "msis_bench")
    i = np.arange(N)
    # the C benchmark's sequence of points: latitude, longitude and UT change at every point
    dates = np.datetime64("2026-06-21T08:03:20") + (i % 1000).astype("timedelta64[s]")
    lats, lons = -60.0 + i % 120, -180.0 + i % 360
    ones = np.ones(N)
    ref = {}
    for h in (400.0, 150.0, 50.0):
        alts = h + i % 100 * (1.0 if h == 400.0 else 0.1)
        ref[h] = per_item(lambda: pymsis.calculate(dates, lons, lats, alts, 150.0 * ones, 150.0 * ones,
                                                   4.0 * np.ones((N, 7)), version=0), N)
    print("NRLMSISE-00: CPU ns per point")
    for key, h in (("gtd7d_400km", 400.0), ("gtd7d_150km", 150.0), ("gtd7d_50km", 50.0)):
        print(f"  {key:28s} C {c[key]:9.1f}   pymsis (Fortran, vectorised) {ref[h]:9.1f}   "
              f"ratio pymsis/C {ref[h] / c[key]:6.2f}")
    k = "atm_density_geodetic_400km"
    print(f"  {k:28s} C {c[k]:9.1f}   (includes the UTC date -> day/UT conversion; "
          f"{c[k] / 5e6 * 100:.3f} % of a 5 ms step)")


if __name__ == "__main__":
    main(sys.argv[1:])
