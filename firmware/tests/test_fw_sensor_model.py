"""The shared sensor model (firmware/lib/sensor_model) natively through cffi.

References: the normal distribution (Kolmogorov-Smirnov with scipy, sample-mean and sample-std
confidence bounds, autocorrelation bound 4/sqrt(N) of white noise), round-half-away-from-zero
computed independently in numpy (float64, from the float32 quotient the C code forms), the
published xoshiro128** algorithm (Blackman & Vigna) written out in Python, and the timing rules of
sensor_model.h (sample k at k*T, readable exactly latency later).
"""
import math

import numpy as np
import pytest
from scipy import stats

SEED = 20260214


def make(fw, lsb=1.0, lo=-32768, hi=32767, odr_us=0, latency_us=0, sd=(0.0, 0.0, 0.0), seed=SEED, **kw):
    ffi, lib = fw
    cfg = ffi.new("sm_config_t *")
    lib.sm_config_default(cfg, lsb, lo, hi)
    cfg.odr_period_us = odr_us
    cfg.latency_us = latency_us
    cfg.seed = seed
    for i in range(3):
        cfg.noise_std[i] = sd[i]
    for k, v in kw.items():
        if k == "misalign":
            for i in range(3):
                for j in range(3):
                    cfg.misalign[i][j] = v[i][j]
        else:
            for i in range(3):
                getattr(cfg, k)[i] = v[i]
    st = ffi.new("sm_state_t *")
    assert lib.sm_init(st, cfg) == lib.SM_OK
    return st


def sample(fw, st, now):
    ffi, lib = fw
    c = ffi.new("int32_t[3]")
    t = ffi.new("uint64_t *")
    rc = lib.sm_sample(st, now, c, t)
    return rc, list(c), int(t[0])


def round_half_away(q):
    q = np.asarray(q, dtype=np.float64)
    return (np.sign(q) * np.floor(np.abs(q) + 0.5)).astype(np.int64)


# ---------------------------------------------------------------- quantisation and saturation
@pytest.mark.parametrize("value,expected", [
    (0.625, 3), (-0.625, -3),      # +-2.5 LSB: half away from zero (42 gives -2 for -2.5)
    (0.375, 2), (-0.375, -2),      # +-1.5 LSB
    (0.125, 1), (-0.125, -1),      # +-0.5 LSB
    (0.12, 0), (-0.12, 0),
    (-0.126, -1), (-0.37, -1), (-0.38, -2),
    (0.0, 0), (-0.0, 0),
    (8191.75, 32767), (8191.875, 32767),     # 32767 and 32767.5 -> saturated at 32767
    (-8192.0, -32768), (-8192.125, -32768),  # -32768 and -32768.5 -> -32768
    (1e30, 32767), (-1e30, -32768),
])
def test_quantize_exact(fw, value, expected):
    _, lib = fw
    assert lib.sm_quantize(value, 0.25, -32768, 32767) == expected


def test_quantize_matches_reference_rounding(fw):
    _, lib = fw
    rng = np.random.default_rng(1)
    lsb = np.float32(1e-4 / 6842)
    vals = (rng.standard_normal(4000) * 2e-4).astype(np.float32)
    halves = ((np.arange(-200, 200) + 0.5) * 0.25).astype(np.float32)  # exact half-LSB points
    got = np.array([lib.sm_quantize(float(v), float(lsb), -32768, 32767) for v in vals])
    ref = np.clip(round_half_away(vals / lsb), -32768, 32767)  # float32 quotient, as in C
    assert np.array_equal(got, ref)
    got_h = np.array([lib.sm_quantize(float(v), 0.25, -1000, 1000) for v in halves])
    assert np.array_equal(got_h, round_half_away(halves / np.float32(0.25)))
    assert np.all(np.abs(got_h) == np.floor(np.abs(halves / 0.25)) + 1)  # symmetric, away from zero


def test_saturation_through_model_and_flag(fw):
    ffi, lib = fw
    st = make(fw, lsb=0.5, lo=-100, hi=99)
    assert lib.sm_push_truth(st, 0, [49.5, -50.0, -50.25]) == 0  # 99, -100, -100.5 -> -100
    rc, c, _ = sample(fw, st, 0)
    assert rc == lib.SM_NEW and c == [99, -100, -100]
    assert lib.sm_flags(st) & lib.SM_FLAG_SATURATED
    lib.sm_push_truth(st, 1, [49.2, -49.7, 0.0])  # 98.4 -> 98, -99.4 -> -99
    rc, c, _ = sample(fw, st, 1)
    assert c == [98, -99, 0] and not lib.sm_flags(st) & lib.SM_FLAG_SATURATED


# ---------------------------------------------------------------- error model
def test_bias_scale_misalignment(fw):
    ffi, lib = fw
    M = [[1.0, 0.01, -0.02], [0.015, 0.99, 0.005], [-0.01, 0.02, 1.01]]
    s = [0.01, -0.02, 0.005]
    b = [3.3, -7.25, 0.4]
    st = make(fw, lsb=0.1, misalign=M, scale=s, bias=b)
    rng = np.random.default_rng(5)
    checked = 0
    for k in range(300):
        x = rng.uniform(-2000, 2000, 3)
        y = np.array(M) @ ((1 + np.array(s)) * x) + np.array(b)
        q = y / 0.1
        if np.any(np.abs(np.abs(q) - np.floor(np.abs(q)) - 0.5) < 1e-2):
            continue  # too near a rounding boundary for float32 arithmetic to be decided
        lib.sm_push_truth(st, k, x.tolist())
        rc, c, t = sample(fw, st, k)
        assert rc == lib.SM_NEW and t == k
        assert c == round_half_away(q).tolist()
        checked += 1
    assert checked > 250


# ---------------------------------------------------------------- noise
def test_xoshiro128starstar_reference(fw):
    ffi, lib = fw
    st = make(fw)
    for i, v in enumerate([1, 2, 3, 4]):
        st.rng[i] = v
    s = [1, 2, 3, 4]
    M32 = 0xFFFFFFFF
    rotl = lambda x, k: ((x << k) | (x >> (32 - k))) & M32  # noqa: E731
    for _ in range(64):
        res = (rotl((s[1] * 5) & M32, 7) * 9) & M32
        t = (s[1] << 9) & M32
        s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3]; s[2] ^= t; s[3] = rotl(s[3], 11)  # noqa: E702
        assert lib.sm_rng_next(st) == res


def test_gaussian_generator_is_normal(fw):
    _, lib = fw
    st = make(fw)
    z = np.array([lib.sm_gauss(st) for _ in range(40000)])
    ks = stats.kstest(z, "norm")
    assert ks.pvalue > 1e-3, ks
    assert abs(z.mean()) < 4 / math.sqrt(z.size)
    assert abs(z.std(ddof=1) - 1) < 4 / math.sqrt(2 * z.size)


def test_gaussian_tails_and_kurtosis(fw):
    """The ziggurat's tail (|z| > r = 3.4426, its own branch) and wedges: tail probabilities within
    4-sigma binomial bounds of the normal distribution's, kurtosis 3 within 4 standard errors."""
    _, lib = fw
    st = make(fw, seed=4242)
    n = 200_000
    z = np.array([lib.sm_gauss(st) for _ in range(n)])
    for x in (1.0, 2.0, 3.0, 3.4426, 4.0):
        p = 2 * stats.norm.sf(x)
        k = int(np.sum(np.abs(z) > x))
        assert abs(k - n * p) < 4 * math.sqrt(n * p * (1 - p)) + 1, (x, k, n * p)
    kurt = np.mean(z**4) / np.mean(z**2) ** 2
    assert abs(kurt - 3) < 4 * math.sqrt(96 / n), kurt
    assert np.abs(z).max() > 4.0  # the tail branch produces values beyond its start


def test_noise_mean_std_whiteness_at_fixed_seed(fw):
    """20000 samples of a constant truth through the full model: mean, std (Sheppard-corrected
    for quantisation) and autocorrelation within 4-sigma statistical bounds; axes independent."""
    ffi, lib = fw
    sd = (8.0, 3.0, 15.0)  # LSB units (lsb = 1)
    bias = (100.0, -50.0, 0.0)
    st = make(fw, lsb=1.0, odr_us=1000, sd=sd, bias=bias)
    n = 20000
    lib.sm_push_truth(st, 0, [0.0, 0.0, 0.0])
    c = ffi.new("int32_t[3]")
    data = np.empty((n, 3))
    for k in range(n):
        assert lib.sm_sample(st, k * 1000, c, ffi.NULL) == lib.SM_NEW
        data[k] = list(c)
    for i in range(3):
        x = data[:, i]
        assert abs(x.mean() - bias[i]) < 4 * sd[i] / math.sqrt(n), i
        std_true = math.sqrt(x.var(ddof=1) - 1 / 12)  # Sheppard: quantisation adds lsb^2/12
        assert abs(std_true / sd[i] - 1) < 4 / math.sqrt(2 * n), (i, std_true)
        xc = x - x.mean()
        for lag in range(1, 21):
            r = np.dot(xc[:-lag], xc[lag:]) / np.dot(xc, xc)
            assert abs(r) < 4 / math.sqrt(n), (i, lag, r)
    cross = np.corrcoef(data.T)
    assert np.all(np.abs(cross[np.triu_indices(3, 1)]) < 4 / math.sqrt(n))


def test_seed_reproducible_and_distinct(fw):
    ffi, lib = fw

    def run(seed):
        st = make(fw, sd=(10.0, 10.0, 10.0), seed=seed)
        out = []
        for k in range(50):
            lib.sm_push_truth(st, k, [0.0, 0.0, 0.0])
            out.append(sample(fw, st, k)[1])
        return out

    assert run(7) == run(7)
    assert run(7) != run(8)


# ---------------------------------------------------------------- ODR and delay line
def test_delay_line_exact_latency(fw):
    """ODR 100 Hz, latency 25 ms: sample k (taken at 10k ms from the truth held then) is not
    readable at t_k + 25 ms - 1 us and is readable at exactly t_k + 25 ms."""
    ffi, lib = fw
    T, L = 10_000, 25_000
    st = make(fw, odr_us=T, latency_us=L)
    # truth = time in ms, pushed every 1 ms from t = 0.5 ms (ZOH: sample k sees floor-ish value)
    pushes = [(500 + 1000 * j, float(j)) for j in range(200)]
    events = sorted([(t, "push", v) for t, v in pushes] +
                    [(k * T + L + d, "read", k) for k in range(1, 15) for d in (-1, 0)])
    seen = {}
    for t, kind, v in events:
        if kind == "push":
            assert lib.sm_push_truth(st, t, [v, -v, 2 * v]) == 0
        else:
            rc, c, ts = sample(fw, st, t)
            seen[(v, t - (v * T + L))] = (rc, c, ts)
    for k in range(1, 15):
        rc_before, _, ts_before = seen[(k, -1)]
        rc_at, c_at, ts_at = seen[(k, 0)]
        assert ts_before == (k - 1) * T, k
        assert rc_at == lib.SM_NEW and ts_at == k * T, k
        held = 10 * k - 1  # last push at or before 10k ms is at (10k - 0.5) ms with value 10k - 1
        assert c_at == [held, -held, 2 * held], k


def test_delay_line_empty_then_stale(fw):
    ffi, lib = fw
    st = make(fw, odr_us=1000, latency_us=3000)
    lib.sm_push_truth(st, 0, [1.0, 2.0, 3.0])
    for now in (0, 1000, 2999):
        assert sample(fw, st, now)[0] == lib.SM_EMPTY
        assert lib.sm_flags(st) & lib.SM_FLAG_NOT_READY
    assert sample(fw, st, 3000) == (lib.SM_NEW, [1, 2, 3], 0)
    assert sample(fw, st, 3500)[0] == lib.SM_STALE
    assert lib.sm_flags(st) & lib.SM_FLAG_STALE
    rc, _, ts = sample(fw, st, 6000)  # samples 1, 2, 3 ready: newest delivered, two overwritten
    assert rc == lib.SM_OVERRUN and ts == 3000


def test_output_data_rate_count(fw):
    ffi, lib = fw
    st = make(fw, odr_us=12_500)  # 80 Hz
    lib.sm_push_truth(st, 0, [0.0, 0.0, 0.0])
    times = []
    for now in range(0, 1_000_001, 1000):
        rc, _, ts = sample(fw, st, now)
        if rc == lib.SM_NEW:
            times.append(ts)
    assert len(times) == 81 and np.all(np.diff(times) == 12_500)


def test_first_sample_after_first_truth_and_long_gap(fw):
    ffi, lib = fw
    st = make(fw, odr_us=10_000, latency_us=20_000)
    lib.sm_push_truth(st, 123_456, [5.0, 5.0, 5.0])
    rc, c, ts = sample(fw, st, 10_000_000)  # a 10 s gap: no stall, newest sample delivered
    assert rc == lib.SM_OVERRUN and ts == 10_000_000 - 20_000
    assert sample(fw, st, 10_009_999)[0] == lib.SM_STALE
    assert sample(fw, st, 10_010_000)[2] == 10_000_000 - 10_000


# ---------------------------------------------------------------- faults
def test_fault_stuck_bias_noise_dropout_windows(fw):
    ffi, lib = fw
    st = make(fw, odr_us=1000, sd=(0.0, 0.0, 2.0))
    lib.sm_push_truth(st, 0, [10.0, 20.0, 0.0])
    assert lib.sm_fault_command(st, lib.SM_FAULT_STUCK, 0b001, [-7.0, 0, 0], 1.0, 5000, 3000, 0) == 0
    assert lib.sm_fault_command(st, lib.SM_FAULT_BIAS_STEP, 0b010, [0, 4.0, 0], 1.0, 6000, 0, 0) == 0
    assert lib.sm_fault_command(st, lib.SM_FAULT_DROPOUT, 0, ffi.NULL, 1.0, 20_000, 5000, 0) == 0
    rows = {}
    for now in range(0, 30_000, 1000):
        rows[now] = sample(fw, st, now) + (lib.sm_flags(st),)
    assert rows[4000][1][:2] == [10, 20] and not rows[4000][3] & lib.SM_FLAG_FAULT
    assert rows[5000][1][0] == -7 and rows[7000][1][0] == -7 and rows[8000][1][0] == 10  # [5, 8) ms
    assert rows[5000][1][1] == 20 and rows[6000][1][1] == 24 and rows[29000][1][1] == 24  # from 6 ms on
    assert rows[5000][3] & lib.SM_FLAG_FAULT
    for now in range(20_000, 25_000, 1000):
        assert rows[now][0] == lib.SM_DROPOUT and rows[now][2] == 19_000
        assert rows[now][3] & lib.SM_FLAG_DROPOUT
    assert rows[25_000][0] == lib.SM_NEW and rows[25_000][2] == 25_000
    assert lib.sm_fault_command(st, lib.SM_FAULT_CLEAR, 0, ffi.NULL, 0.0, 0, 0, 30_000) == 0
    assert sample(fw, st, 31_000)[1][:2] == [10, 20]


def test_fault_noise_increase_and_sequence_kept(fw):
    ffi, lib = fw

    def run(fault):
        st = make(fw, odr_us=1000, sd=(4.0, 4.0, 4.0))
        if fault:
            lib.sm_fault_command(st, lib.SM_FAULT_NOISE_INCREASE, 0b100, ffi.NULL, 5.0, 0, 0, 0)
        lib.sm_push_truth(st, 0, [0.0, 0.0, 0.0])
        c = ffi.new("int32_t[3]")
        out = []
        for k in range(8000):
            lib.sm_sample(st, k * 1000, c, ffi.NULL)
            out.append(list(c))
        return np.array(out, dtype=float)

    base, noisy = run(False), run(True)
    assert np.array_equal(base[:, :2], noisy[:, :2])  # same noise draws on the unaffected axes
    n = base.shape[0]
    ratio = noisy[:, 2].std(ddof=1) / base[:, 2].std(ddof=1)
    assert abs(ratio - 5.0) < 5.0 * 6 / math.sqrt(2 * n)


def test_stuck_nan_holds_last(fw):
    ffi, lib = fw
    st = make(fw)
    lib.sm_push_truth(st, 0, [1.0, 2.0, 3.0])
    sample(fw, st, 0)
    lib.sm_fault_command(st, lib.SM_FAULT_STUCK, 0b111, [math.nan] * 3, 1.0, 0, 0, 1)
    lib.sm_push_truth(st, 1, [9.0, 9.0, 9.0])
    assert sample(fw, st, 1)[1] == [1, 2, 3]


# ---------------------------------------------------------------- errors
def test_config_errors_name_the_field(fw):
    ffi, lib = fw
    cfg = ffi.new("sm_config_t *")
    st = ffi.new("sm_state_t *")
    cases = [("lsb", 0.0, lib.SM_E_LSB), ("lsb", math.inf, lib.SM_E_LSB), ("count_max", -40000, lib.SM_E_RANGE)]
    for field, val, code in cases:
        lib.sm_config_default(cfg, 1.0, -32768, 32767)
        setattr(cfg, field, val)
        assert lib.sm_init(st, cfg) == code, field
    lib.sm_config_default(cfg, 1.0, -32768, 32767)
    cfg.odr_period_us, cfg.latency_us = 1000, lib.SM_DELAY_MAX * 1000
    assert lib.sm_init(st, cfg) == lib.SM_E_LATENCY
    cfg.latency_us = (lib.SM_DELAY_MAX - 1) * 1000
    assert lib.sm_init(st, cfg) == lib.SM_OK
    lib.sm_config_default(cfg, 1.0, -32768, 32767)
    cfg.noise_std[1] = -1.0
    assert lib.sm_init(st, cfg) == lib.SM_E_NOISE
    lib.sm_config_default(cfg, 1.0, -32768, 32767)
    cfg.misalign[2][0] = math.nan
    assert lib.sm_init(st, cfg) == lib.SM_E_PARAM
    assert lib.sm_init(st, ffi.NULL) == lib.SM_E_ARG


def test_truth_errors(fw):
    ffi, lib = fw
    st = make(fw)
    assert lib.sm_push_truth(st, 100, [0.0, math.nan, 0.0]) == lib.SM_E_ARG
    assert lib.sm_push_truth(st, 100, [math.inf, 0.0, 0.0]) == lib.SM_E_ARG
    assert lib.sm_push_truth(st, 100, [0.0, 0.0, 0.0]) == 0
    assert lib.sm_push_truth(st, 99, [0.0, 0.0, 0.0]) == lib.SM_E_TIME
    assert lib.sm_fault_command(st, 9, 0, ffi.NULL, 1.0, 0, 0, 0) == lib.SM_E_ARG
    assert lib.sm_fault_command(st, lib.SM_FAULT_NOISE_INCREASE, 1, ffi.NULL, -2.0, 0, 0, 0) == lib.SM_E_NOISE


# ---------------------------------------------------------------- computing ahead
def test_prepare_never_changes_results(fw):
    """sm_prepare (the firmware computes the next sample while idle) must give exactly the samples
    and noise sequence of a model that never prepares, even when a truth, a fault or an ODR change
    arrives between the preparation and the sample's instant."""
    ffi, lib = fw

    def run(prepare):
        st = make(fw, odr_us=1000, latency_us=2000, sd=(5.0, 5.0, 5.0), seed=99,
                  misalign=[[1, 0.01, 0], [0, 1, 0], [0, 0, 1]])
        out = []
        c = ffi.new("int32_t[3]")
        t = ffi.new("uint64_t *")
        prepared = 0
        for k in range(400):
            now = k * 250
            if k % 7 == 0:
                lib.sm_push_truth(st, now, [float(k), -2.0 * k, 0.5 * k])
            if k == 150:
                lib.sm_fault_command(st, lib.SM_FAULT_BIAS_STEP, 7, [30.0, 0, 0], 1.0, 0, 0, now)
            if k == 250:
                lib.sm_set_odr(st, 1500)
            rc = lib.sm_sample(st, now, c, t)
            out.append((rc, list(c), int(t[0])))
            if prepare:
                prepared += lib.sm_prepare(st, now, 10_000 if k % 3 else 500)
        return out, prepared

    (plain, _), (ahead, prepared) = run(False), run(True)
    assert prepared > 100  # many preparations, most of them discarded by the next truth
    assert plain == ahead
    assert sum(1 for r in plain if r[0] == lib.SM_NEW) > 80  # ~1 kHz then 667 Hz over 0.1 s
