#!/usr/bin/env python3
"""SGP4/SDP4 speed: classhil against python-sgp4 (Vallado's C++), measured in the same run.

Usage: bench_sgp4.py [PATH_TO_C_BENCH] [N]   (default build/orbit/bench_sgp4, N = 1e6; built by `make bench`)

1. The cost of one C call chl_sgp4() (rt_core/bench/bench_sgp4.c, a C loop of N calls).
2. Tle.propagate_many(t) (one cffi call, loop in C) against Satrec.sgp4_array(jd, fr) (python-sgp4's
   C++ loop) over the same N times spread over three days, for a LEO, a GEO and a Molniya orbit.
   Both results are compared first, so the two sides do the same work. Times are process CPU time
   (best of 3) because the build machine is shared.
"""
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from sgp4.api import Satrec

from classhil.core import Tle

ROOT = Path(__file__).resolve().parent.parent
CASES = {
    "LEO (ISS, SGP4)": ("1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927",
                        "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"),
    "GEO (24 h resonance)": ("1 24208U 96044A   06177.04061740 -.00000094  00000-0  10000-3 0  1600",
                             "2 24208   3.8536  80.0121 0026640 311.0977  48.3000  1.00778054 36119"),
    "Molniya (12 h resonance)": ("1 08195U 75081A   06176.33215444  .00000099  00000-0  11873-3 0   813",
                                 "2 08195  64.1586 279.0717 6877146 264.7651  20.2257  2.00491383225656"),
}


def c_figures(binary, n):
    out = subprocess.run([str(binary), str(n)], check=True, capture_output=True, text=True).stdout
    return {f[1]: float(f[2]) for f in (ln.split() for ln in out.splitlines()) if f and f[0] == "sgp4_bench"}


def best_cpu(fn, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def main(argv):
    binary = Path(argv[0]) if argv else ROOT / "build" / "orbit" / "bench_sgp4"
    n = int(float(argv[1])) if len(argv) > 1 else 1_000_000
    c = c_figures(binary, n)
    print(f"SGP4/SDP4, {n} propagations over 3 days (CPU time)")
    print("  one C call chl_sgp4():  " + ", ".join(
        f"{k} {c[k]:.0f} ns" for k in ("leo", "geo", "molniya")) +
        f"   (chl_sgp4_init: {c['init_leo']:.0f} / {c['init_geo']:.0f} / {c['init_molniya']:.0f} ns)")
    ratios = []
    for name, (l1, l2) in CASES.items():
        tle, sat = Tle(l1, l2), Satrec.twoline2rv(l1, l2)
        ts = np.linspace(0.0, 3 * 1440.0, n)
        jd = np.full(n, sat.jdsatepoch)
        fr = sat.jdsatepochF + ts / 1440.0
        r, _, code = tle.propagate_many(ts)
        e, rr, _ = sat.sgp4_array(jd, fr)
        assert not code.any() and not e.any()
        # sgp4_array's times pass through (jd, fr): compare at the same tsince on a sample
        k = np.arange(0, n, max(1, n // 1000))
        dmax = max(np.abs(r[i] - np.array(sat.sgp4_tsince(float(ts[i]))[1])).max() for i in k)
        t_me = best_cpu(lambda: tle.propagate_many(ts))
        t_ref = best_cpu(lambda: sat.sgp4_array(jd, fr))
        ratios.append(t_ref / t_me)
        print(f"  {name:26s} Tle.propagate_many {t_me / n * 1e9:7.1f} ns/prop ({n / t_me / 1e6:5.2f} M/s), "
              f"Satrec.sgp4_array {t_ref / n * 1e9:7.1f} ns/prop ({n / t_ref / 1e6:5.2f} M/s), "
              f"ratio {t_ref / t_me:5.2f}x, max |dr| {dmax:.1e} km")
    ok = min(ratios) >= 1.0
    print(f"bench_sgp4: {'OK' if ok else 'SLOW'}: Tle.propagate_many is {min(ratios):.2f}x to {max(ratios):.2f}x "
          f"the speed of python-sgp4's Satrec.sgp4_array; one C call {c['leo']:.0f} ns (LEO)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
