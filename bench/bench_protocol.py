#!/usr/bin/env python3
"""STATE frame encode+decode throughput: the C library (protocol/bench/bench_chp.c, built by mk/protocol.mk)
and the Python codec (classhil.protocol), measured in the same run, with their ratio.

Also prints both against the link budget the protocol must sustain: STATE telemetry at 1 kHz (the fastest
loop rate of classrt) as a reference rate; ratio > 1 means headroom."""
import argparse
import subprocess
import time

from classhil.protocol import STATE, FrameDecoder, encode_frame

REQUIRED_HZ = 1000.0


def python_rate(seconds=1.0):
    s = STATE(q_ib=[0.5] * 4, r_eci=[6.7e6, 6.7e6 + 1, 6.7e6 + 2], v_eci=[7.6e3, 7.6e3 - 1, 7.6e3 - 2],
              B_b=[2e-5] * 3, omega_b=[0.01] * 3, step_count=12345)
    dec = FrameDecoder()
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(500):
            s.step_count += 1
            s.seq = n & 0xFFFF
            s.time_us = n * 10000
            got = dec.feed(encode_frame(s))
            assert len(got) == 1 and got[0].step_count == s.step_count
            n += 1
        t = time.perf_counter() - t0
        if t >= seconds:
            return n / t, n, t


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--c-bench", required=True, help="path of the built bench_chp executable")
    a = ap.parse_args()
    out = subprocess.run([a.c_bench], capture_output=True, text=True, check=True).stdout.split()
    c_rate = float(out[1])
    py, n, t = python_rate()
    print("protocol bench: STATE frame (252 B payload, 268 B on the wire) encode + stream-decode + unpack")
    print(f"  C       {c_rate:12,.0f} frames/s  ({c_rate * 268 / 1e6:.1f} MB/s)")
    print(f"  Python  {py:12,.0f} frames/s  ({n} frames in {t:.2f} s)")
    print(f"  ratio C / Python          = {c_rate / py:8.1f}")
    print(f"  ratio Python / {REQUIRED_HZ:.0f} Hz need  = {py / REQUIRED_HZ:8.1f}")
    print(f"  ratio C / {REQUIRED_HZ:.0f} Hz need       = {c_rate / REQUIRED_HZ:8.1f}")


if __name__ == "__main__":
    main()
