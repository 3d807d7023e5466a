"""The C library running on its targets: the ATmega328P (avr-gcc, simavr) and aarch64 (cross gcc, qemu-user).

protocol/tests/c/chp_selftest.c decodes every golden vector, decodes it into its struct and encodes it again.
On aarch64 the result must be the vector itself. On the AVR, where double is binary32, messages with f64
fields come back with those fields rounded to binary32 (round to nearest even, overflow to infinity) and
everything else bit for bit; the expected frames are computed here with numpy's IEEE conversion."""
import re
import subprocess
from pathlib import Path

import numpy as np

from classhil.protocol import encode_frame
from classhil.protocol.vectors import load_vectors, vector_message

ROOT = Path(__file__).resolve().parents[2]
VECTORS = load_vectors()
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def write_frames_header(path):
    frames = [bytes.fromhex(v["frame_hex"]) for v in VECTORS]
    data = b"".join(frames)
    path.write_text(
        f"#define SELFTEST_N {len(frames)}\n"
        f"static const uint16_t selftest_len[SELFTEST_N] PROGMEM = {{{', '.join(str(len(f)) for f in frames)}}};\n"
        f"static const uint8_t selftest_data[{len(data)}] PROGMEM = {{{', '.join(str(b) for b in data)}}};\n")


def build(cc_args, tmp_path, out):
    write_frames_header(tmp_path / "chp_selftest_frames.h")
    cmd = cc_args + ["-std=c11", "-Wall", "-Wextra", "-Werror", f"-I{ROOT}/protocol/c", f"-I{ROOT}/protocol/tests/c",
                     f"-I{tmp_path}", str(ROOT / "protocol/tests/c/chp_selftest.c"), str(ROOT / "protocol/c/chp.c"),
                     str(ROOT / "protocol/c/chp_msgs.c"), "-o", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)


def parse(text):
    """-> list of (status, frame bytes) per vector, from the self-test's output lines."""
    status, hexes = {}, {}
    for line in ANSI.sub("", text).splitlines():
        line = line.strip().rstrip(".")
        m = re.fullmatch(r"(\d+) (-?\d+)", line)
        if m and int(m.group(1)) not in status:
            status[int(m.group(1))] = int(m.group(2))
            continue
        m = re.fullmatch(r"(\d+) ([0-9a-f]+)", line)
        if m:
            hexes[int(m.group(1))] = hexes.get(int(m.group(1)), "") + m.group(2)
    assert "E" in [ANSI.sub("", ln).strip().rstrip(".") for ln in text.splitlines()], "self-test did not finish"
    return [(status.get(i), bytes.fromhex(hexes.get(i, ""))) for i in range(len(VECTORS))]


def as_avr_would(vec):
    """The vector's message with its f64 fields passed through binary32, as the AVR's double does."""
    msg = vector_message(vec)
    for f in msg.SPEC.fields:
        if f.type == "f64":
            with np.errstate(over="ignore"):
                v = np.asarray(getattr(msg, f.name), dtype=np.float64).astype(np.float32).astype(np.float64)
            setattr(msg, f.name, v.tolist())
    return encode_frame(msg)


def test_selftest_on_aarch64_under_qemu(tmp_path):
    exe = tmp_path / "selftest_aarch64"
    build(["aarch64-linux-gnu-gcc", "-O2", "-static"], tmp_path, exe)
    r = subprocess.run(["qemu-aarch64", str(exe)], capture_output=True, text=True, timeout=60, check=True)
    results = parse(r.stdout)
    for vec, (status, frame) in zip(VECTORS, results):
        assert status == len(frame) and frame.hex() == vec["frame_hex"], vec["path"]


def test_selftest_on_atmega328p_under_simavr(tmp_path):
    elf = tmp_path / "selftest.elf"
    build(["avr-gcc", "-mmcu=atmega328p", "-Os"], tmp_path, elf)
    size = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    sections = {m.group(1): int(m.group(2)) for m in re.finditer(r"^\.(\w+)\s+(\d+)", size, re.M)}
    assert sections["data"] + sections.get("bss", 0) < 2048 - 512, size    # leaves room for the stack
    r = subprocess.run(["simavr", "-m", "atmega328p", "-f", "16000000", str(elf)], capture_output=True, text=True,
                       timeout=120)
    results = parse(r.stdout + r.stderr)
    n_f64 = 0
    for vec, (status, frame) in zip(VECTORS, results):
        want = as_avr_would(vec)
        n_f64 += want.hex() != vec["frame_hex"]
        assert status == len(frame) and frame == want, (vec["path"], frame.hex(), want.hex())
    assert n_f64 >= 3      # STATE's typical, max and min vectors really exercise the f64 narrowing
