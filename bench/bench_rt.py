"""classrt real-time bench (make bench-rt, part of make bench).

1. Wake-up latency of classrt's 5 ms attitude loop against Debian's cyclictest (rt-tests) measured in
   the same run, at the same policy (SCHED_FIFO), priority (80) and period (5 ms), on the same CPU
   (classrt pins its real-time thread to the last CPU, rt.cpu auto; cyclictest gets -a on that CPU),
   interleaved in rounds so both see the same machine load; both histograms read with the same
   percentile rule.
   Target: classrt p99 within 1.2x of cyclictest's.
2. Step compute time p99 as a fraction of the 5 ms period.
3. Round trip of one lockstep STEP -> STEP_REPLY + STATE over loopback TCP, from a minimal client
   (pre-encoded STEP frames, counting frame delimiters), against 42's text socket (51 us per exchange,
   as published for 42's lockstep "EXTERNAL" interface).
Environment: BENCH_RT_SECONDS (per round, default 2), BENCH_RT_ROUNDS (default 10). Short rounds, the
order swapped every round, so a change of load on this shared machine falls on both programs alike
(4 x 5 s rounds gave p99 ratios from 0.9 to 1.9 from one run to the next here).
"""
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "rt_core" / "tests"))
from classrt_util import NATIVE, build, config_text, rt_cpu  # noqa: E402

from classhil.protocol import HELLO, PROTOCOL_VERSION, SPEC_DIGEST, STEP, STOP, encode_frame  # noqa: E402

PERIOD_US = 5000
PRIO = 80
SECONDS = float(os.environ.get("BENCH_RT_SECONDS", "2"))
ROUNDS = int(os.environ.get("BENCH_RT_ROUNDS", "10"))
REF_42_RTT_US = 51.0


def percentile(hist, p):
    """Nearest-rank percentile of a {us: count} histogram (crt_hist_percentile_us's rule)."""
    n = sum(hist.values())
    rank = max(1, -(-(p * n) // 100))         # ceil(p/100 * n), p an integer
    cum = 0
    for us in sorted(hist):
        cum += hist[us]
        if cum >= rank:
            return us
    return max(hist)


def run_classrt(tmp, policy, runtime_us=1000):
    cfg = Path(tmp) / "bench.cfg"
    cfg.write_text(config_text(**{"sim__duration_s": str(SECONDS), "rt__priority": str(PRIO),
                                  "rt__runtime_us": str(runtime_us)}))
    stats = Path(tmp) / "s.json"
    subprocess.run([str(NATIVE), "--config", str(cfg), "--stats", str(stats), "--policy", policy, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL, timeout=SECONDS + 30)
    st = json.loads(stats.read_text())
    wake = {b: c for b, c in st["histogram"]["wake_latency"]["buckets"]}
    comp = {b: c for b, c in st["histogram"]["step_compute"]["buckets"]}
    for h, name in ((wake, "wake_latency"), (comp, "step_compute")):   # beyond 2 ms, as cyclictest counts it
        if st["histogram"][name]["overflow"]:
            h[2000] = h.get(2000, 0) + st["histogram"][name]["overflow"]
    return st, wake, comp


def run_cyclictest():
    loops = int(SECONDS * 1e6 / PERIOD_US)
    pin = ["-a", str(rt_cpu())] if rt_cpu() is not None else []
    out = subprocess.run(["cyclictest", "-q", "-m", "-p", str(PRIO), "-i", str(PERIOD_US), "-l", str(loops),
                          "-h", "2000"] + pin, capture_output=True, text=True, check=True,
                         timeout=SECONDS + 30).stdout
    hist = {}
    for line in out.splitlines():
        m = re.match(r"^(\d{6}) (\d+)", line)
        if m and int(m.group(2)):
            hist[int(m.group(1))] = int(m.group(2))
    over = re.search(r"# Histogram Overflows: (\d+)", out)
    if over and int(over.group(1)):
        hist[2000] = hist.get(2000, 0) + int(over.group(1))
    return hist


def run_cyclicdeadline(tmp):
    """rt-tests' SCHED_DEADLINE reference: one thread, 5 ms period, runtime 3 ms; avg and max only."""
    js = Path(tmp) / "cd.json"
    subprocess.run(["cyclicdeadline", "-q", "-i", str(PERIOD_US), "-t", "1", "-D", str(int(SECONDS)),
                    f"--json={js}"], check=True, capture_output=True, timeout=SECONDS + 30)
    t = json.loads(js.read_text())["thread"]["0"]
    return t["avg"], t["max"]


def merge(a, b):
    for k, v in b.items():
        a[k] = a.get(k, 0) + v


def lockstep_rtt(n=3000):
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "ls.cfg"
        cfg.write_text(config_text())
        p = subprocess.Popen([str(NATIVE), "--lockstep", "--config", str(cfg), "--quiet"], stdout=subprocess.PIPE,
                             text=True)
        port = int(re.search(r":(\d+)", p.stdout.readline()).group(1))
        s = socket.create_connection(("127.0.0.1", port))
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.sendall(encode_frame(HELLO(protocol_version=PROTOCOL_VERSION, role=0, node_name="bench",
                                     spec_digest=SPEC_DIGEST)))
        time.sleep(0.2)
        s.recv(65536)
        frames = [encode_frame(STEP(t_us=PERIOD_US * (k + 1))) for k in range(n)]
        rtt = []
        for f in frames:
            t0 = time.perf_counter_ns()
            s.sendall(f)
            zeros = 0
            while zeros < 2:                      # STEP_REPLY and STATE, each ends with 0x00
                zeros += s.recv(65536).count(0)
            rtt.append((time.perf_counter_ns() - t0) / 1000)
        s.sendall(encode_frame(STOP(reason=0)))
        p.wait(10)
    return rtt


def main():
    build()
    wake_c, wake_ct, comp = {}, {}, {}
    misses = 0
    max_c = 0.0
    pol = None
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(ROUNDS):
            if r % 2:
                merge(wake_ct, run_cyclictest())
            st, w, c = run_classrt(tmp, "fifo")
            merge(wake_c, w)
            merge(comp, c)
            misses += st["deadline_misses"]
            max_c = max(max_c, st["wake_latency_us"]["max"])
            pol = st["sched_policy"]
            if not r % 2:
                merge(wake_ct, run_cyclictest())
        st_dl, w_dl, _ = run_classrt(tmp, "deadline", runtime_us=3000)
        cd_avg, cd_max = run_cyclicdeadline(tmp)
    p99_c, p99_ct = percentile(wake_c, 99), percentile(wake_ct, 99)
    p50_c, p50_ct = percentile(wake_c, 50), percentile(wake_ct, 50)
    ratio = p99_c / max(p99_ct, 1)
    print(f"bench_rt: wake-up latency, {ROUNDS} x {SECONDS:g} s at {1e6 / PERIOD_US:g} Hz, {pol} prio {PRIO}:")
    print(f"  classrt    p50 {p50_c} us  p99 {p99_c} us  max {max_c:.0f} us  misses {misses}")
    print(f"  cyclictest p50 {p50_ct} us  p99 {p99_ct} us  max {max(wake_ct)} us (2000 = histogram overflow)")
    print(f"  (percentiles in whole us from 1 us histograms; 2000 means 'beyond the 2 ms histogram')")
    print(f"  p99 ratio classrt/cyclictest = {ratio:.2f} (target <= 1.2): {'OK' if ratio <= 1.2 else 'ABOVE TARGET'}")
    print(f"  SCHED_DEADLINE 5 ms / 3 ms runtime: classrt ({st_dl['sched_policy']}) mean "
          f"{st_dl['wake_latency_us']['mean']:.1f} us max {st_dl['wake_latency_us']['max']:.0f} us "
          f"p99 {percentile(w_dl, 99)} us misses {st_dl['deadline_misses']}; cyclicdeadline mean {cd_avg:.1f} us "
          f"max {cd_max} us; mean ratio {st_dl['wake_latency_us']['mean'] / max(cd_avg, 1e-9):.2f}")
    c99 = percentile(comp, 99)
    print(f"bench_rt: step compute p50 {percentile(comp, 50)} us  p99 {c99} us = {c99 / PERIOD_US:.4f} of the period")
    rtt = lockstep_rtt()
    med = statistics.median(rtt)
    p99 = sorted(rtt)[int(0.99 * len(rtt))]
    print(f"bench_rt: lockstep round trip (STEP -> STEP_REPLY + STATE, loopback TCP) median {med:.1f} us  "
          f"p99 {p99:.1f} us; 42's text socket {REF_42_RTT_US:g} us: ratio {med / REF_42_RTT_US:.2f}")


if __name__ == "__main__":
    main()
