"""Compares physics1_dump's output on two machines (x86_64 native and aarch64 under qemu) with a
tolerance, never bit for bit: arm64 ERFA and gcc fuse multiply-adds, so the last bits differ.

    python physics1_cross_compare.py NATIVE.txt AARCH64.txt

Each value is compared relative to the largest magnitude in its row (a near-zero component of a
vector is judged against the vector's size). Exit status 1 on any difference beyond RTOL, on a
missing or extra row, or when fewer than MIN_VALUES values were compared (an empty dump must not
pass). Prints the number of values compared, how many differ at all, and the largest difference.
"""
import sys

RTOL = 1e-12      # ~20x the largest difference measured (5.7e-14); FMA rounding amplified by SGP4 over a day
MIN_VALUES = 2500


def read(path):
    rows = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            parts = line.split()
            if len(parts) < 3:
                raise SystemExit(f"{path}:{n}: malformed line {line!r}")
            rows[(parts[0], int(parts[1]))] = [float(x) for x in parts[2:]]
    return rows


def main(native_path, cross_path):
    a, b = read(native_path), read(cross_path)
    if a.keys() != b.keys():
        missing = sorted(a.keys() ^ b.keys())[:5]
        print(f"physics1-cross: rows differ between the machines, e.g. {missing}")
        return 1
    count = differ = 0
    worst, worst_key, bad = 0.0, None, []
    for key in sorted(a):
        x, y = a[key], b[key]
        if len(x) != len(y):
            bad.append(f"{key}: {len(x)} values vs {len(y)}")
            continue
        scale = max((abs(v) for v in x if v == v), default=0.0) or 1.0
        for i, (u, w) in enumerate(zip(x, y)):
            count += 1
            if u != u or w != w:          # NaN must match NaN
                if (u != u) != (w != w):
                    bad.append(f"{key}[{i}]: {u!r} vs {w!r}")
                continue
            d = abs(u - w) / scale
            differ += u != w
            if d > worst:
                worst, worst_key = d, (key, i)
            if d > RTOL:
                bad.append(f"{key}[{i}]: {u!r} vs {w!r} (relative {d:.2e})")
    print(f"physics1-cross: {count} values in {len(a)} rows compared, {differ} not bit-identical, "
          f"largest relative difference {worst:.2e} at {worst_key} (tolerance {RTOL:.0e})")
    if count < MIN_VALUES:
        print(f"physics1-cross: only {count} values (< {MIN_VALUES}): the dump is incomplete")
        return 1
    for line in bad[:20]:
        print("  beyond tolerance:", line)
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
