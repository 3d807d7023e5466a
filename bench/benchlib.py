"""Helpers shared by the benchmark scripts: reading a C bench's figures and timing a Python call.

CPU time of the process is used throughout, because the build machine is shared with other jobs.
"""
import subprocess
import time


def c_figures(binary, arg, tag):
    """Runs a C bench (`binary arg`) and returns {name: value} from its lines `TAG NAME VALUE ...`."""
    out = subprocess.run([str(binary), str(arg)], check=True, capture_output=True, text=True).stdout
    return {f[1]: float(f[2]) for f in (ln.split() for ln in out.splitlines()) if f and f[0] == tag}


def per_item(fn, n, repeat=3):
    """Best-of-`repeat` CPU time of fn() divided by the n items it processes, in ns."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best / n * 1e9
