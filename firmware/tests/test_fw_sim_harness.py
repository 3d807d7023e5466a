"""The simavr harness itself (firmware/sim/harness), checked on its own tiny test firmware
(firmware/sim/testfw: an Arduino Wire slave, a UART echo, analogRead(A0) -> PWM on D9), so that a
failure in the sketch tests can be told apart from a harness failure.

References: the ATmega328P TWI slave protocol as the Arduino Wire library (twi.c) uses it, the
bus timing of I2C at 100 kHz (9 SCL periods per byte), the ADC transfer function
(counts = V * 1024 / 5 V), and the exact solution of the R-L circuit for the coil model.
"""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim" / "py"))
from classhil_simavr import FirmwareSim, I2CNack, SimError, build  # noqa: E402

ADDR = 0x1E


@pytest.fixture(scope="module")
def sim():
    build("testfw")
    with FirmwareSim("testfw") as s:
        s.run_us(5000)
        yield s


def test_wire_slave_register_reads(sim):
    assert sim.read_reg(ADDR, 0x0F) == 0x3D
    data, dur = sim.i2c_read(ADDR, 0x0F | 0x80, 6)
    assert list(data) == [0x3D] + [r ^ 0x5A for r in range(0x10, 0x15)]
    # START + SLA+W + SUB + Sr + SLA+R + 6 bytes + STOP = 84 SCL periods at 100 kHz, plus stretching
    assert 840 <= dur < 1100
    data, _ = sim.i2c_read(ADDR, 0x12, 3)          # no auto-increment: the same register
    assert list(data) == [0x12 ^ 0x5A] * 3


def test_wire_slave_write_then_read_back(sim):
    sim.i2c_write(ADDR, bytes([0x20 | 0x80, 0x11, 0x22, 0x33]))
    data, _ = sim.i2c_read(ADDR, 0x20 | 0x80, 4)
    assert list(data) == [0x11, 0x22, 0x33, 0x23 ^ 0x5A]


def test_wrong_address_is_not_acknowledged(sim):
    with pytest.raises(I2CNack) as e:
        sim.i2c_read(0x1D, 0x0F, 1)
    assert e.value.at == 0
    assert sim.read_reg(ADDR, 0x0F) == 0x3D       # the bus is still usable


def test_faster_bus_clock(sim):
    sim.cmd("i2c_speed 400000")
    try:
        data, dur = sim.i2c_read(ADDR, 0x0F | 0x80, 6)
        assert data[0] == 0x3D and 210 <= dur < 500   # 84 periods of 2.5 us plus stretching
    finally:
        sim.cmd("i2c_speed 100000")


def test_uart_both_ways(sim):
    """1 kB through the echo at 115200 Bd: nothing lost or reordered, at the line rate (simavr moves
    a byte every 11 bit times, the harness never faster than 10)."""
    sim.uart_recv()
    data = bytes(range(256)) * 4
    t0 = sim.time_us()
    sim.uart_send(data)
    sim.uart_drain(200_000)
    t_line = sim.t_us - t0
    assert 1024 * 10 / 115200 * 1e6 <= t_line <= 1024 * 11.5 / 115200 * 1e6
    assert sim.uart_wait(len(data), 20_000) == len(data)
    assert sim.uart_recv() == bytes((b + 1) & 0xFF for b in data)


def test_adc_and_pwm(sim):
    for mv in (1000.0, 2500.0, 4000.0):
        sim.adc(0, mv)
        sim.run_us(3000)
        counts = math.floor(mv * 1024 / 5000)
        assert sim.pwm("D9") == pytest.approx((counts // 4) / 255, abs=1e-6)
        assert sim.pin("D8") == (1 if counts > 512 else 0, 1)


def test_coil_model_matches_the_rl_step_response(sim):
    """Duty 0.8 on D9 steps the coil; its current must follow i = V d / R (1 - exp(-t R / L))."""
    sim.adc(0, 0.0)
    sim.run_us(3000)
    r, l, v = 2.0, 0.004, 10.0
    sim.coil(0, pwm="D9", adc=1, r=r, l=l, v=v, mv_per_a=100, zero_mv=0)
    sim.adc(0, 4000.0)                               # -> analogRead 819 -> OCR1A 204 -> 0.8
    trace = []
    t0 = None
    for t, i in sim.coil_trace(50, 200):
        if t0 is None and i[0] > 0:
            t0 = t - 50                                  # the step lands inside the first period
        trace.append((t, i[0]))
    d = 204 / 255
    t = np.array([tt for tt, _ in trace]) - t0
    i = np.array([ii for _, ii in trace])
    ref = np.where(t > 0, v * d / r * (1 - np.exp(-np.clip(t, 0, None) * 1e-6 * r / l)), 0.0)
    # within one 10 us integration step and one 50 us trace period of timing
    assert np.max(np.abs(i - ref)) < v * d / r * (60e-6 * r / l)
    assert i[-1] == pytest.approx(ref[-1], rel=1e-3) and i[-1] > 0.99 * v * d / r


def test_bad_commands_are_refused_with_the_reason(sim):
    with pytest.raises(SimError, match="bad hex"):
        sim.cmd("uart_send 0g")
    with pytest.raises(SimError, match="unknown command"):
        sim.cmd("frobnicate")
    with pytest.raises(SimError, match="pwm=D4: not a PWM pin"):
        sim.cmd("coil 1 pwm=D4 adc=2")
    assert sim.read_reg(ADDR, 0x0F) == 0x3D


def test_data_nack_when_the_wire_buffer_is_full():
    """Wire's slave buffer holds 32 bytes: it ACKs SUB + 31 data bytes and the byte that fills it,
    then writes TWEA = 0, so the master sees the 34th byte refused (status 0x88). The slave is then
    in not-addressed mode with TWEA = 0, which per the datasheet ignores its own address: Wire
    (twi.c, TW_SR_DATA_NACK) never sets TWEA again, so it stays deaf. The harness shows that."""
    with FirmwareSim("testfw") as s:
        s.run_us(5000)
        with pytest.raises(I2CNack) as e:
            s.i2c_write(ADDR, bytes([0x30 | 0x80]) + bytes(range(1, 40)))
        assert e.value.at == 34
        with pytest.raises(I2CNack) as e:
            s.read_reg(ADDR, 0x0F)
        assert e.value.at == 0


def test_missing_elf_is_reported_by_name(tmp_path):
    import subprocess
    from classhil_simavr import HARNESS
    missing = tmp_path / "nope.elf"
    r = subprocess.run([str(HARNESS), str(missing)], capture_output=True, text=True, input="", timeout=10)
    assert r.returncode != 0 and "nope.elf" in r.stderr
