#!/usr/bin/env python3
"""Environment functions on the 5 ms simulation step: the cost of one C call, and ratios against
references measured in the same run (CPU time, the machine is shared):
  - the per-step fast GCRS->ITRS matrix against the full IAU 2006/2000A one (C) and against
    pyerfa's vectorised eraC2t06a per date (the reference implementation astropy uses);
  - the Sun interpolator against the full eraEpv00 evaluation, and against astropy's
    get_body_barycentric per date (vectorised);
  - TEME -> GCRS (C) against astropy's TEME -> GCRS per state (vectorised).

Usage: bench_env.py [PATH_TO_C_BENCH]   (default build/env/bench_env, built by `make bench`)
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
from benchlib import c_figures, per_item  # noqa: E402
N = 2000


def main(argv):
    binary = Path(argv[0]) if argv else ROOT / "build" / "env" / "bench_env"
    c = c_figures(binary, 200000, "env_bench")

    import erfa
    from astropy.utils import iers
    iers.conf.auto_download = False
    import astropy.units as u
    from astropy.coordinates import GCRS, TEME, CartesianRepresentation, get_body_barycentric
    from astropy.time import Time

    jd = 2461388.625 + np.arange(N) * 0.005 / 86400.0
    ns_erfa = per_item(lambda: erfa.c2t06a(jd, 0.0, jd, 0.0, 0.0, 0.0), N)
    t = Time(jd, format="jd", scale="utc")
    ns_astro_sun = per_item(lambda: get_body_barycentric("sun", t) - get_body_barycentric("earth", t), N, 1)
    r = np.tile([6778.0, 1000.0, 200.0], (N, 1)).T
    teme = TEME(CartesianRepresentation(r * u.km), obstime=t)
    ns_astro_teme = per_item(lambda: teme.transform_to(GCRS(obstime=t)), N, 1)

    step_ns = 5e6
    print("Environment on the 5 ms step: CPU ns per call")
    for k in ("gcrs_to_itrs_fast", "gcrs_to_itrs_full", "earth_rot_init", "teme_to_gcrs", "sun_interp_eval",
              "sun_eci_full", "eclipse_fraction", "density_exponential", "density_harris_priester",
              "ecef_to_geodetic", "lvlh_dcm"):
        print(f"  C {k:26s} {c[k]:10.1f} ns  ({100 * c[k] / step_ns:.4f} % of a 5 ms step)")
    print(f"  pyerfa c2t06a vectorised      {ns_erfa:10.1f} ns per date")
    print(f"  astropy geometric Sun         {ns_astro_sun:10.1f} ns per date (vectorised)")
    print(f"  astropy TEME->GCRS            {ns_astro_teme:10.1f} ns per state (vectorised)")
    print(f"  ratio full / fast GCRS->ITRS (C)          {c['gcrs_to_itrs_full'] / c['gcrs_to_itrs_fast']:8.1f}x")
    print(f"  ratio pyerfa c2t06a / fast GCRS->ITRS     {ns_erfa / c['gcrs_to_itrs_fast']:8.1f}x")
    print(f"  ratio full / interpolated Sun (C)         {c['sun_eci_full'] / c['sun_interp_eval']:8.1f}x")
    print(f"  ratio astropy Sun / interpolated Sun      {ns_astro_sun / c['sun_interp_eval']:8.1f}x")
    print(f"  ratio astropy TEME->GCRS / C              {ns_astro_teme / c['teme_to_gcrs']:8.1f}x")


if __name__ == "__main__":
    main(sys.argv[1:])
