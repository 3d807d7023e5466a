"""The Raspberry Pi 4 build (aarch64, ERFA static) under qemu-aarch64: --selftest passes and a short
lockstep exchange over TCP (20 STEPs of 50 ms) gives the native build's states to rounding: same step
counts, q_ib within 1e-12 and r_eci within 1e-6 m. Not bit for bit: GCC fuses a*b+c into FMAs on
aarch64 and the two libms may differ in the last bit."""
import os
import subprocess
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from classrt_util import AARCH64, NATIVE, QEMU, Classrt, Client, build, config_text  # noqa: E402

from classhil.protocol import STEP, STOP  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def _build():
    build()
    build(cross=True)


def test_aarch64_binary_is_arm_and_erfa_static():
    out = subprocess.run(["file", str(AARCH64)], capture_output=True, text=True).stdout
    assert "ARM aarch64" in out
    needed = subprocess.run(["aarch64-linux-gnu-readelf", "-d", str(AARCH64)], capture_output=True,
                            text=True).stdout
    assert "liberfa" not in needed and "libm.so" in needed


def test_aarch64_selftest_under_qemu():
    p = subprocess.run(QEMU + [str(AARCH64), "--selftest"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "selftest: PASS" in p.stdout


def test_aarch64_lockstep_exchange_matches_native(tmp_path):
    cfg = config_text()
    results = []
    for exe, wrapper in ((AARCH64, QEMU), (NATIVE, ())):
        d = tmp_path / exe.parent.name
        d.mkdir()
        rt = Classrt(d, ["--lockstep", "--quiet"], cfg, exe=exe, wrapper=wrapper)
        c = Client(rt.port)
        c.recv("HELLO", timeout=20)
        states = []
        for t in range(50_000, 1_000_001, 50_000):
            c.send(STEP(t_us=t))
            assert c.recv("STEP_REPLY", timeout=20).t_us == t
            states.append(c.recv("STATE", timeout=20))
        c.send(STOP(reason=0))
        assert rt.wait(20) == 0
        results.append(states)
    a, n = results
    assert len(a) == len(n) == 20
    for sa, sn in zip(a, n):
        assert sa.step_count == sn.step_count
        # same C code, two compilers and FPUs: equal to rounding (FMA contraction differs on aarch64)
        assert max(abs(x - y) for x, y in zip(sa.q_ib, sn.q_ib)) < 1e-12
        assert max(abs(x - y) for x, y in zip(sa.r_eci, sn.r_eci)) < 1e-6
