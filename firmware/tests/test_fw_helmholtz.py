"""Helmholtz cage controller (firmware/lib/helmholtz) natively: field-to-current mapping against
numpy.linalg, slew and current limits, the PI loop closed around an exact discretisation of an
R-L coil (i' = (V d - R i) / L), the 100 ms watchdog ramp-down, overcurrent trip, and the EEPROM
record (CRC) through the storage interface."""
import math

import numpy as np
import pytest

R, L, V = 5.0, 10e-3, 12.0  # coil resistance, inductance, H-bridge supply
DT = 1e-3                   # control period of the sketch


def cal_default(fw):
    ffi, lib = fw
    cal = ffi.new("fw_hh_cal_t *")
    lib.fw_hh_cal_default(cal)
    return cal


def make(fw, cal=None):
    ffi, lib = fw
    cal = cal or cal_default(fw)
    hh = ffi.new("fw_hh_t *")
    assert lib.fw_hh_init(hh, cal) == 0
    return hh


class Coils:
    """Three independent R-L coils driven by duty * V, exactly integrated over one period."""

    def __init__(self, cal):
        self.i = np.zeros(3)
        self.a = math.exp(-R * DT / L)
        self.gain = [cal.adc_a_per_count[k] for k in range(3)]
        self.zero = [cal.adc_zero[k] for k in range(3)]

    def adc(self):
        return [int(min(1023, max(0, round(self.zero[k] + self.i[k] / self.gain[k])))) for k in range(3)]

    def advance(self, duty):
        self.i = self.i * self.a + (V * np.asarray(duty) / R) * (1 - self.a)


def run(fw, hh, coils, t0_us, n, setpoint_every=None, B=None):
    ffi, lib = fw
    log = []
    for k in range(n):
        t = t0_us + k * 1000
        if setpoint_every and k % setpoint_every == 0:
            assert lib.fw_hh_setpoint(hh, B, t) == 0
        lib.fw_hh_step(hh, coils.adc(), t, DT)
        duty = [hh.duty[j] for j in range(3)]
        coils.advance(duty)
        log.append((t, coils.i.copy(), duty, hh.faults))
    return log


def test_inverse_against_numpy(fw):
    ffi, lib = fw
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(size=(3, 3)) * 1e-4 + np.eye(3) * 3e-4
        out = ffi.new("float[9]")
        assert lib.fw_hh_inv3(a.ravel().tolist(), out) == 0
        assert np.allclose(np.array(list(out)).reshape(3, 3), np.linalg.inv(a), rtol=2e-4, atol=0)
    assert lib.fw_hh_inv3([1, 2, 3, 2, 4, 6, 0, 0, 1], out) == lib.FW_HH_E_SINGULAR


def test_setpoint_to_currents(fw):
    ffi, lib = fw
    hh = make(fw)
    K = np.array([[1.1e-4, 2e-6, -3e-6], [1e-6, 0.9e-4, 4e-6], [-2e-6, 1e-6, 1.0e-4]])
    B0 = np.array([20e-6, -5e-6, 42e-6])
    assert lib.fw_hh_set_field_cal(hh, K.ravel().tolist(), B0.tolist()) == 0
    B = np.array([50e-6, 10e-6, -30e-6])
    assert lib.fw_hh_setpoint(hh, B.tolist(), 0) == 0
    i_ref = np.linalg.solve(K, B - B0)
    assert np.allclose([hh.i_target[k] for k in range(3)], i_ref, rtol=1e-5)
    assert not hh.faults & lib.FW_HH_F_SETPOINT_CLIPPED
    assert lib.fw_hh_setpoint(hh, [1e-3, 0.0, 0.0], 0) == 0  # 8.9 A > 2 A
    assert hh.i_target[0] == pytest.approx(2.0) and hh.faults & lib.FW_HH_F_SETPOINT_CLIPPED
    assert lib.fw_hh_setpoint(hh, [math.nan, 0.0, 0.0], 0) == lib.FW_HH_E_ARG
    assert lib.fw_hh_set_field_cal(hh, [0.0] * 9, [0.0] * 3) == lib.FW_HH_E_SINGULAR


def test_pi_loop_tracks_rl_coil_with_slew_limit(fw):
    ffi, lib = fw
    cal = cal_default(fw)
    hh = make(fw, cal)
    coils = Coils(cal)
    B = [1.0e-4, -0.5e-4, 1.5e-4]  # K = 1e-4 T/A: 1, -0.5, 1.5 A
    log = run(fw, hh, coils, 0, 300, setpoint_every=10, B=B)
    refs = np.array([1.0, -0.5, 1.5])
    # slew limit 20 A/s: after 25 ms the reference can be at most 0.5 A
    i25 = log[24][1]
    assert np.all(np.abs(i25) <= 0.5 + 0.02)
    tail = np.array([row[1] for row in log[150:]])
    assert np.all(np.abs(tail - refs) < 0.02), np.abs(tail - refs).max()  # within 2 ADC counts
    assert abs(tail[:, 0].mean() - 1.0) < 0.005
    peak = np.array([row[1] for row in log]).max(axis=0)
    assert peak[0] < 1.05 and peak[2] < 1.55  # overshoot below 5 %
    assert not log[-1][3] & lib.FW_HH_F_WATCHDOG


def test_watchdog_ramps_to_zero_within_100ms(fw):
    ffi, lib = fw
    cal = cal_default(fw)
    hh = make(fw, cal)
    coils = Coils(cal)
    B = [2.0e-4, -2.0e-4, 1.0e-4]  # 2 A, -2 A (at the limit), 1 A
    log = run(fw, hh, coils, 0, 200, setpoint_every=5, B=B)
    t_last = 195_000  # last setpoint
    assert np.all(np.abs(log[-1][1] - [2, -2, 1]) < 0.03)
    log = run(fw, hh, coils, 200_000, 150)
    by_t = {row[0]: row for row in log}
    assert not by_t[200_000][3] & lib.FW_HH_F_WATCHDOG
    assert by_t[t_last + 50_000][3] & lib.FW_HH_F_WATCHDOG
    for t, i, duty, _ in log:
        if t >= t_last + 100_000:
            assert duty == [0.0, 0.0, 0.0], t
            assert np.all(np.abs(i) < 0.02), (t, i)
    # the ramp is gradual, not a cut: the current is still above half at 60 ms after the setpoint
    assert abs(by_t[t_last + 60_000][1][0]) > 1.0


def test_watchdog_before_first_setpoint(fw):
    ffi, lib = fw
    cal = cal_default(fw)
    hh = make(fw, cal)
    coils = Coils(cal)
    log = run(fw, hh, coils, 0, 20)
    assert all(row[2] == [0.0, 0.0, 0.0] for row in log)
    assert log[-1][3] & lib.FW_HH_F_WATCHDOG


def test_overcurrent_trips_coil(fw):
    ffi, lib = fw
    cal = cal_default(fw)
    hh = make(fw, cal)
    lib.fw_hh_setpoint(hh, [1e-4, 0.0, 0.0], 0)
    adc = [512 + int(2.6 / cal.adc_a_per_count[0]), 512, 512]  # 2.6 A > 1.25 * 2 A
    lib.fw_hh_step(hh, adc, 1000, DT)
    assert hh.faults & lib.FW_HH_F_OVERCURRENT and hh.duty[0] == 0.0
    lib.fw_hh_step(hh, [512, 512, 512], 2000, DT)
    assert hh.duty[0] == 0.0  # latched until the next setpoint
    lib.fw_hh_setpoint(hh, [1e-4, 0.0, 0.0], 3000)
    lib.fw_hh_step(hh, [512, 512, 512], 4000, DT)
    assert hh.duty[0] > 0.0 and not hh.faults & lib.FW_HH_F_OVERCURRENT


def test_calibration_record_roundtrip_and_corruption(fw):
    ffi, lib = fw
    mem = bytearray(b"\xff" * 1024)

    @ffi.callback("int(void *, uint16_t, uint8_t *, uint16_t)")
    def rd(ctx, addr, buf, n):
        ffi.memmove(buf, bytes(mem[addr:addr + n]), n)
        return 0

    @ffi.callback("int(void *, uint16_t, const uint8_t *, uint16_t)")
    def wr(ctx, addr, buf, n):
        mem[addr:addr + n] = ffi.buffer(buf, n)[:]
        return 0

    st = ffi.new("fw_storage_t *", {"read": rd, "write": wr, "ctx": ffi.NULL})
    cal = cal_default(fw)
    out = cal_default(fw)
    assert lib.fw_hh_cal_load(st, 16, out) == lib.FW_HH_E_CHECKSUM  # erased EEPROM
    for k in range(9):
        cal.K[k] = 1e-4 * (1 + k / 10) if k % 4 == 0 else 1e-6 * k
    cal.B_offset[2] = 47e-6
    cal.kp, cal.wd_timeout_ms = 0.8, 60
    assert lib.fw_hh_cal_save(st, 16, cal) == 0
    assert lib.fw_hh_cal_load(st, 16, out) == 0
    assert bytes(ffi.buffer(out)) == bytes(ffi.buffer(cal))
    mem[16 + 40] ^= 0x01  # one flipped bit in a stored float
    fresh = cal_default(fw)
    before = bytes(ffi.buffer(fresh))
    assert lib.fw_hh_cal_load(st, 16, fresh) == lib.FW_HH_E_CHECKSUM
    assert bytes(ffi.buffer(fresh)) == before


def test_driver_fault_turns_coils_off_and_ramps_back(fw):
    ffi, lib = fw
    cal = cal_default(fw)
    hh = make(fw, cal)
    coils = Coils(cal)
    B = [1.0e-4, 1.0e-4, 1.0e-4]
    run(fw, hh, coils, 0, 100, setpoint_every=10, B=B)
    assert np.all(np.abs(coils.i - 1.0) < 0.02)
    lib.fw_hh_set_driver_fault(hh, 1)
    log = run(fw, hh, coils, 100_000, 20, setpoint_every=10, B=B)
    assert all(row[2] == [0.0, 0.0, 0.0] for row in log) and log[-1][3] & lib.FW_HH_F_DRIVER_FAULT
    assert np.all(np.abs(coils.i) < 0.01)
    lib.fw_hh_set_driver_fault(hh, 0)
    log = run(fw, hh, coils, 120_000, 100, setpoint_every=10, B=B)
    i10 = log[9][1]
    assert np.all(i10 < 0.2 + 0.02)  # back through the 20 A/s slew limit, no step
    assert np.all(np.abs(log[-1][1] - 1.0) < 0.02) and not log[-1][3] & lib.FW_HH_F_DRIVER_FAULT


def test_supply_low_has_hysteresis(fw):
    ffi, lib = fw
    hh = make(fw)
    bit = lib.FW_HH_F_SUPPLY_LOW
    for v, want in [(12.0, 0), (10.49, bit), (10.9, bit), (11.0, 0), (10.6, 0), (float("nan"), bit), (11.5, 0)]:
        lib.fw_hh_set_supply(hh, v, 10.5)
        assert hh.faults & bit == want, (v, hh.faults)
