"""Each sketch's platformio.ini parses offline with PlatformIO itself and points at real folders.

PlatformIO's registry is unreachable here, so `pio run` cannot download the atmelavr platform;
what CI can check is that PlatformIO reads each project as a user's `pio run -t upload` will, that
the Uno and Nano environments target the ATmega328P boards, and that every shared library and
include folder the ini names exists (the code comes in place, never copied).
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

FW = Path(__file__).resolve().parent.parent
PIO = Path(sys.executable).with_name("pio")
SKETCHES = ["arduino_mag", "arduino_gyro", "helmholtz"]
BOARDS = {"uno": "uno", "nano": "nanoatmega328"}


def _config(sketch):
    env = dict(os.environ, PLATFORMIO_SETTING_ENABLE_TELEMETRY="No",
               PLATFORMIO_SETTING_CHECK_PLATFORMIO_INTERVAL="3650")
    out = subprocess.run([str(PIO), "project", "config", "-d", str(FW / sketch), "--json-output"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    return {sec: dict(items) for sec, items in json.loads(out.stdout)}


def _as_list(v):
    return v if isinstance(v, list) else [x for x in str(v).splitlines() if x.strip()]


@pytest.mark.parametrize("sketch", SKETCHES)
def test_platformio_ini_parses_offline(sketch):
    cfg = _config(sketch)
    for env, board in BOARDS.items():
        sec = cfg[f"env:{env}"]
        assert sec["platform"] == "atmelavr" and sec["board"] == board
        assert "arduino" in _as_list(sec["framework"])
        assert int(sec["monitor_speed"]) == 250000  # the sketches' line rate (firmware/README.md)
    assert cfg["env:native"]["platform"] == "native"
    assert (FW / sketch / "src" / "main.cpp").is_file()


@pytest.mark.parametrize("sketch", SKETCHES)
def test_shared_code_comes_in_place(sketch):
    cfg = _config(sketch)
    base = FW / sketch
    seen = 0
    for name, sec in cfg.items():
        if not name.startswith("env:"):
            continue
        for dep in _as_list(sec.get("lib_deps", [])):
            assert dep.startswith("symlink://"), f"{sketch} {name}: {dep} is not the shared code in place"
            target = (base / dep[len("symlink://"):]).resolve()
            assert target.is_dir() and any(target.glob("*.[ch]*")), f"{sketch} {name}: {dep} -> {target}"
            seen += 1
        for flag in _as_list(sec.get("build_flags", [])):
            if flag.startswith("-I"):
                assert (base / flag[2:]).resolve().is_dir(), f"{sketch} {name}: {flag}"
    assert seen >= 3
