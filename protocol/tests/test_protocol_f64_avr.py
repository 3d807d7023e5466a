"""The binary32 <-> binary64 conversions that carry f64 fields on the AVR (where double is 32 bits),
checked bit for bit against the host FPU (numpy's IEEE conversions) on edge cases and random patterns."""
import numpy as np

N_RANDOM = 200_000


def f32_edges():
    e = [0, 0x80000000, 1, 0x80000001, 0x007FFFFF, 0x00800000, 0x00800001, 0x3F800000, 0xBF800000,
         0x7F7FFFFF, 0xFF7FFFFF, 0x7F800000, 0xFF800000, 0x7FC00000, 0xFFC00000, 0x7F800001, 0x7FBFFFFF]
    e += [1 << k for k in range(23)]
    return np.array(e, dtype=np.uint32)


def f64_edges():
    def bits(x):
        return int(np.array([x], dtype=np.float64).view(np.uint64)[0])
    f32max = float(np.finfo(np.float32).max)
    tiny = float(np.finfo(np.float32).smallest_subnormal)
    vals = [0.0, -0.0, 1.0, -1.0, f32max, -f32max, tiny, -tiny, tiny / 2, tiny * 1.5, tiny * 2.5, tiny / 2 * 1.0000001,
            float(np.finfo(np.float32).tiny), float(np.finfo(np.float32).tiny) * (1 - 2**-24), 1e300, -1e300,
            5e-324, np.inf, -np.inf, np.nan, 1 + 2**-24, 1 + 3 * 2**-24, 1 + 2**-24 + 2**-50, 3.4028235677973366e38,
            f32max * (1 + 2**-25), f32max * (1 + 2**-24)]
    out = [bits(v) for v in vals]
    # halfway cases around every binary32 exponent: mantissa ...1 followed by 1000...0 and neighbours
    for exp in range(1023 - 160, 1023 + 130, 3):
        for man in (1 << 28, (1 << 28) | (1 << 29), (1 << 28) - 1, (1 << 28) + 1, (0xFFFFFF << 29) | (1 << 28)):
            out.append((exp << 52) | man)
            out.append((1 << 63) | (exp << 52) | man)
    return np.array(out, dtype=np.uint64)


def canon32(b):
    f = b.view(np.float32)
    return np.where(np.isnan(f), np.uint32(0x7FC00000), b)


def canon64(b):
    f = b.view(np.float64)
    return np.where(np.isnan(f), np.uint64(0x7FF8000000000000), b)


def test_widening_is_exact(clib):
    rng = np.random.default_rng(7)
    pats = np.concatenate([f32_edges(), rng.integers(0, 2**32, N_RANDOM, dtype=np.uint64).astype(np.uint32)])
    with np.errstate(invalid="ignore"):     # signalling NaN patterns
        want = canon64(pats.view(np.float32).astype(np.float64).view(np.uint64))
    got = np.array([clib.lib.chp_f64bits_from_f32bits(int(p)) for p in pats], dtype=np.uint64)
    bad = np.nonzero(got != want)[0]
    assert bad.size == 0, [(hex(pats[i]), hex(got[i]), hex(want[i])) for i in bad[:5]]


def test_narrowing_rounds_to_nearest_even(clib):
    rng = np.random.default_rng(8)
    # random doubles concentrated where binary32 lives (exponents 2^-160 .. 2^130), plus fully random patterns
    exps = rng.integers(1023 - 160, 1023 + 130, N_RANDOM, dtype=np.uint64)
    mans = rng.integers(0, 2**52, N_RANDOM, dtype=np.uint64)
    signs = rng.integers(0, 2, N_RANDOM, dtype=np.uint64)
    focused = (signs << np.uint64(63)) | (exps << np.uint64(52)) | mans
    pats = np.concatenate([f64_edges(), focused, rng.integers(0, 2**63, N_RANDOM // 4, dtype=np.uint64)])
    with np.errstate(over="ignore", invalid="ignore"):
        want = canon32(pats.view(np.float64).astype(np.float32).view(np.uint32))
    got = np.array([clib.lib.chp_f32bits_from_f64bits(int(p)) for p in pats], dtype=np.uint32)
    bad = np.nonzero(got != want)[0]
    assert bad.size == 0, [(hex(pats[i]), hex(got[i]), hex(want[i])) for i in bad[:5]]
