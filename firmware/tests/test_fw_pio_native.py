"""The sketches' PlatformIO native suites (firmware/<sketch>/test/*/test_main.c, `pio test -e native`)
compiled with the host gcc and run, so that they cannot rot while CI has no PlatformIO platform to
run them with: the same sources the native env names (firmware/lib, protocol/c), a small Unity
shim (tests/unity_shim/unity.h), -Wall -Wextra -Werror. Each suite must report every test passed;
a shim self-test proves a failed assertion makes the suite fail."""
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FW = ROOT / "firmware"
SUITES = sorted(FW.glob("*/test/*/test_main.c"))
SOURCES = sorted(FW.glob("lib/*/*.c")) + sorted((ROOT / "protocol" / "c").glob("*.c"))


def build_and_run(main_c, tmp_path):
    exe = tmp_path / "suite"
    cc = ["gcc", "-std=c11", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{FW / 'tests' / 'unity_shim'}",
          f"-I{FW / 'lib'}", f"-I{FW / 'lib' / 'sensor_model'}", f"-I{ROOT / 'protocol' / 'c'}",
          str(main_c), *map(str, SOURCES), "-lm", "-o", str(exe)]
    r = subprocess.run(cc, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)


def test_every_sketch_has_a_suite():
    assert {p.parts[-4] for p in SUITES} == {"arduino_mag", "arduino_gyro", "helmholtz"}


@pytest.mark.parametrize("main_c", SUITES, ids=[p.parts[-4] for p in SUITES])
def test_pio_native_suite_passes(main_c, tmp_path):
    r = build_and_run(main_c, tmp_path)
    n_run = r.stdout.count(": PASS") + r.stdout.count(": FAIL")
    assert r.returncode == 0 and ": FAIL" not in r.stdout and n_run >= 2, r.stdout
    assert f"{n_run} tests, 0 failures" in r.stdout


def test_a_failed_assertion_fails_the_suite(tmp_path):
    bad = tmp_path / "bad.c"
    bad.write_text('#include <unity.h>\nvoid setUp(void) {}\nvoid tearDown(void) {}\n'
                   'static void t_int(void) { TEST_ASSERT_EQUAL_INT16(-3, -2); }\n'
                   'static void t_float(void) { TEST_ASSERT_FLOAT_WITHIN(0.1f, 1.0f, 1.2f); }\n'
                   'static void t_ok(void) { TEST_ASSERT_EQUAL_HEX8(0x3D, 0x3D); }\n'
                   'int main(void) { UNITY_BEGIN(); RUN_TEST(t_int); RUN_TEST(t_float); RUN_TEST(t_ok);'
                   ' return UNITY_END(); }\n')
    r = build_and_run(bad, tmp_path)
    assert r.returncode == 2 and "3 tests, 2 failures" in r.stdout, r.stdout
