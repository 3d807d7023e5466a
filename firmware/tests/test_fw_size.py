"""`make firmware`'s size gate (firmware/tools/fw_size.sh): each sketch ELF fits an ATmega328P with
margin (flash under 28 KB, static RAM under 1.5 KB, from avr-size), and the gate really fails a
build over a limit."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ELFS = [f"build/firmware/{s}.elf" for s in ("arduino_mag", "arduino_gyro", "helmholtz")]
LINE = re.compile(r"^(\S+)\s+flash\s+(\d+) / (\d+) B .*static RAM\s+(\d+) / (\d+) B .*\s(ok|TOO-BIG)$")


def gate(flash_max, ram_max):
    r = subprocess.run(["make", "-s", "--no-print-directory", *ELFS], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(["bash", "firmware/tools/fw_size.sh", str(flash_max), str(ram_max), *ELFS], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    rows = {m.group(1): m for m in map(LINE.match, r.stdout.splitlines()) if m}
    assert len(rows) == 3, r.stdout
    return r.returncode, rows


def test_every_sketch_fits_with_margin():
    rc, rows = gate(28 * 1024, 1536)
    for name, m in rows.items():
        flash, ram = int(m.group(2)), int(m.group(4))
        print(f"\n{name}: flash {flash} B, static RAM {ram} B")
        assert 4000 < flash <= 28 * 1024 and 200 < ram <= 1536 and m.group(6) == "ok", m.group(0)
    assert rc == 0


def test_the_gate_fails_a_build_over_a_limit():
    rc, rows = gate(20_000, 1536)      # the sensor sketches are above 20 000 B of flash
    assert rc == 1 and rows["arduino_mag"].group(6) == "TOO-BIG" and rows["helmholtz"].group(6) == "ok"
    rc, rows = gate(28 * 1024, 1000)   # and above 1000 B of RAM
    assert rc == 1 and rows["arduino_gyro"].group(6) == "TOO-BIG"
