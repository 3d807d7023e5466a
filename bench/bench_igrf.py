#!/usr/bin/env python3
"""IGRF-14 at degree 13: the cost of one evaluation in C, against ppigrf vectorised (per point).

Usage: bench_igrf.py [PATH_TO_C_BENCH]   (default build/igrf/bench_igrf, built by `make bench`)

The C figures come from rt_core/bench/bench_igrf.c (a C loop over 1024 LEO positions). In the same
run, ppigrf.igrf_gc evaluates N points at one date in one vectorised call, and classhil's own array
path (numpy in, loop in C through cffi) does the same points. All times are CPU time of the process,
because the build machine is shared.
"""
import datetime as dt
import sys
from pathlib import Path

import numpy as np
import ppigrf

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
from benchlib import c_figures, per_item  # noqa: E402
N = 20000


def main(argv):
    binary = Path(argv[0]) if argv else ROOT / "build" / "igrf" / "bench_igrf"
    c = c_figures(binary, 3000, "igrf_bench")
    rng = np.random.default_rng(1)
    r = rng.uniform(6671.0, 7371.0, N)
    colat = np.degrees(np.arccos(rng.uniform(-1, 1, N)))
    lon = rng.uniform(-180, 180, N)
    date = dt.datetime(2026, 4, 20)
    ns_pp = per_item(lambda: ppigrf.igrf_gc(r, colat, lon, date), N)

    from classhil.core import igrf_geocentric
    year = 2026.3
    ns_py = per_item(lambda: igrf_geocentric("igrf14", year, r, colat, lon), N)

    print("IGRF-14, degree 13, one evaluation (CPU time per point)")
    print(f"  C chl_igrf_eval_ecef        {c['eval_ecef']:9.1f} ns   (aim < 2000 ns)")
    print(f"  C chl_igrf_eval_geocentric  {c['eval_geocentric']:9.1f} ns")
    print(f"  C chl_igrf_coef_at          {c['coef_at']:9.1f} ns   (once per coefficient update)")
    print(f"  C chl_igrf_geodetic         {c['geodetic_with_coef_at']:9.1f} ns   (coefficients + conversion + field)")
    print(f"  classhil igrf_geocentric    {ns_py:9.1f} ns   (numpy arrays of {N}, loop in C)")
    print(f"  ppigrf igrf_gc vectorised   {ns_pp:9.1f} ns   ({N} points, one date)")
    print(f"  ratio ppigrf / C eval_ecef        {ns_pp / c['eval_ecef']:7.1f}x")
    print(f"  ratio ppigrf / classhil (Python)  {ns_pp / ns_py:7.1f}x")
    ok = c["eval_ecef"] < 2000.0
    print(f"bench_igrf: {'OK' if ok else 'SLOW'}: C evaluation {c['eval_ecef']:.0f} ns "
          f"({'under' if ok else 'over'} the 2 us aim), {ns_pp / c['eval_ecef']:.1f}x faster than ppigrf per point")


if __name__ == "__main__":
    main(sys.argv[1:])
