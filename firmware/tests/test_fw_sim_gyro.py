"""The real arduino_gyro ELF (L3GD20H emulator) under simavr, read as a flight-computer driver would.

Expected values from the L3GD20H datasheet (ST DocID023469): WHO_AM_I 0xD7, CTRL4.FS 245/500/2000
dps -> 8.75/17.5/70 mdps/LSB, CTRL1 reset 0x07 (power-down), ODR 100 Hz at DR = 00.
"""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim" / "py"))
from classhil_simavr import FirmwareSim, I2CNack, build, send_frames, send_truth  # noqa: E402

from classhil.protocol import ENUMS, SENSOR_CONFIG  # noqa: E402

ADDR_HIGH, ADDR_LOW = 0x6B, 0x6A
WHO_AM_I, CTRL1, CTRL4, STATUS, OUT_X_L = 0x0F, 0x20, 0x23, 0x27, 0x28
AUTOINC = 0x80
MDPS = {0: 8.75, 1: 17.5, 2: 70.0}              # mdps/LSB by CTRL4.FS (datasheet table 4)
GYRO = ENUMS["sensor_kind"].gyroscope
SENSOR_ID = 1
P100 = 10_000.0


@pytest.fixture(scope="module")
def sim():
    build("arduino_gyro")
    with FirmwareSim("arduino_gyro", pins={"D2": 1, "D3": 1}) as s:   # SDO high -> 0x6B, register mode
        s.run_us(20_000)
        yield s


def configure(sim, noise=(0.0, 0.0, 0.0), seed=7, latency_us=0):
    send_frames(sim, SENSOR_CONFIG(sensor_id=SENSOR_ID, kind=GYRO, bias=[0.0] * 3, scale=[0.0] * 3,
                                   misalignment=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], noise_sd=list(noise),
                                   full_scale=math.radians(2000), odr_hz=0.0, latency_us=latency_us, seed=seed,
                                   i2c_address=ADDR_HIGH))


def read_xyz(sim):
    data, dur = sim.i2c_read(ADDR_HIGH, OUT_X_L | AUTOINC, 6)
    return np.frombuffer(data, dtype="<i2").astype(int), dur


def round_away(x):
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


def test_who_am_i_and_address(sim):
    sim.reset()
    sim.run_us(20_000)
    assert sim.read_reg(ADDR_HIGH, WHO_AM_I) == 0xD7
    assert sim.read_reg(ADDR_HIGH, CTRL1) == 0x07             # reset: power-down, axes enabled
    with pytest.raises(I2CNack):
        sim.read_reg(ADDR_LOW, WHO_AM_I)


def test_low_address_strap():
    build("arduino_gyro")
    with FirmwareSim("arduino_gyro", pins={"D2": 0, "D3": 1}) as s:
        s.run_us(20_000)
        assert s.read_reg(ADDR_LOW, WHO_AM_I) == 0xD7


def test_power_down_gives_no_data(sim):
    configure(sim)
    sim.write_reg(ADDR_HIGH, CTRL1, 0x07)
    send_truth(sim, SENSOR_ID, GYRO, [0.1, 0.2, 0.3])
    sim.run_us(3 * P100)
    assert sim.read_reg(ADDR_HIGH, STATUS) & 0x08 == 0


@pytest.mark.parametrize("fs", [0, 1, 2])
def test_full_scale_sets_mdps_per_lsb(sim, fs):
    configure(sim)
    sim.write_reg(ADDR_HIGH, CTRL4, 0x80 | fs << 4)           # BDU, as a careful driver sets
    sim.write_reg(ADDR_HIGH, CTRL1, 0x0F)                     # PD = 1, XYZ on, 100 Hz
    w_dps = np.array([12.3417, -101.2093, 230.4478])          # inside +-245 dps, away from .5 counts
    send_truth(sim, SENSOR_ID, GYRO, np.radians(w_dps))
    sim.run_us(3 * P100)
    assert sim.read_reg(ADDR_HIGH, STATUS) & 0x08
    got, dur = read_xyz(sim)
    want = [round_away(w * 1000.0 / MDPS[fs]) for w in w_dps]
    # float32 on the AVR: the count is exact unless the value sits within 1e-3 of a rounding edge
    assert list(got) == want, f"FS={fs}: {list(got)} != {want} ({MDPS[fs]} mdps/LSB)"
    assert sim.read_reg(ADDR_HIGH, CTRL4) == 0x80 | fs << 4


def test_saturation_and_data_rate(sim):
    configure(sim)
    sim.write_reg(ADDR_HIGH, CTRL4, 0x80)                     # BDU
    sim.write_reg(ADDR_HIGH, CTRL1, 0x0F)
    send_truth(sim, SENSOR_ID, GYRO, np.radians([300.0, -300.0, 1.0]))   # beyond +-286.7 dps of int16
    sim.run_us(3 * P100)
    assert sim.read_reg(ADDR_HIGH, STATUS) & 0x08             # ZYXDA before the burst, as a driver polls
    got, _ = read_xyz(sim)
    assert list(got) == [32767, -32768, round_away(1000.0 / 8.75)]
    rises, t_end = [], sim.t_us + 10 * P100
    while len(rises) < 4 and sim.t_us < t_end:
        if sim.read_reg(ADDR_HIGH, STATUS) & 0x08:
            rises.append(sim.t_us)
            read_xyz(sim)
        else:
            sim.run_us(500)
    gaps = np.diff(rises)
    print(f"\nL3GD20H 100 Hz: ZYXDA rises {np.round(gaps)} us apart")
    assert len(rises) == 4 and np.all(np.abs(gaps - P100) < 2000), gaps


def test_noise_matches_configured_sigma(sim):
    sigma = np.radians([0.2, 0.3, 0.4])                       # 22.9, 34.3, 45.7 LSB at 245 dps
    configure(sim, noise=sigma)
    sim.write_reg(ADDR_HIGH, CTRL4, 0x80)                     # BDU: no axis half from the next sample
    sim.write_reg(ADDR_HIGH, CTRL1, 0x0F)
    w = np.radians([5.0, -7.0, 9.0])
    send_truth(sim, SENSOR_ID, GYRO, w)
    sim.run_us(3 * P100)
    read_xyz(sim)
    x = []
    while len(x) < 60:
        if sim.read_reg(ADDR_HIGH, STATUS) & 0x08:
            x.append(read_xyz(sim)[0])
        else:
            sim.run_us(1000)
    x = np.array(x, dtype=float)
    lsb = math.radians(8.75e-3)
    n = len(x)
    sd_want = sigma / lsb
    assert np.all(np.abs(x.mean(axis=0) - w / lsb) < 4 * sd_want / math.sqrt(n))
    ratio = x.std(axis=0, ddof=1) / sd_want
    assert np.all((ratio > 0.65) & (ratio < 1.38)), ratio     # 99.99 % chi-square band, 59 dof


@pytest.mark.parametrize("bdu", [False, True])
def test_block_data_update(sim, bdu):
    """CTRL4.BDU: an axis whose LSB has been read keeps its MSB until that is read too, even if a new
    sample came meanwhile; without BDU the MSB already belongs to the new sample."""
    configure(sim)
    sim.write_reg(ADDR_HIGH, CTRL4, 0x80 if bdu else 0x00)
    sim.write_reg(ADDR_HIGH, CTRL1, 0x0F)
    a, b = round_away(100.0 / 8.75e-3), round_away(-50.0 / 8.75e-3)
    send_truth(sim, SENSOR_ID, GYRO, np.radians([100.0, 0.0, 0.0]))
    sim.run_us(3 * P100)
    lo = sim.read_reg(ADDR_HIGH, OUT_X_L)
    assert lo == a & 0xFF
    send_truth(sim, SENSOR_ID, GYRO, np.radians([-50.0, 0.0, 0.0]))
    sim.run_us(3 * P100)
    hi = sim.read_reg(ADDR_HIGH, OUT_X_L + 1)
    assert hi == ((a if bdu else b) >> 8) & 0xFF
    sim.run_us(2 * P100)
    assert read_xyz(sim)[0][0] == b
    sim.write_reg(ADDR_HIGH, CTRL4, 0x00)


@pytest.mark.parametrize("latency_us", [0, 35_000])
def test_latency_delivers_a_rate_step_late(sim, latency_us):
    """A rate step sent at t_b is sampled at the next 100 Hz instant t_k = ceil(t_b / P) P and is
    readable at t_k + latency, not before (sensor_model timing). 35 ms is off the sample grid: the
    sample of t_k becomes readable 5 ms after the instant t_k + 30 ms, not at a sample instant."""
    configure(sim, latency_us=latency_us)
    sim.write_reg(ADDR_HIGH, CTRL4, 0x80)                     # BDU: each axis whole
    sim.write_reg(ADDR_HIGH, CTRL1, 0x0F)                     # 100 Hz, 245 dps
    lsb = math.radians(8.75e-3)
    w1, w2 = np.radians([10.0, -20.0, 30.0]), np.radians([-40.0, 50.0, -60.0])
    want1 = [round_away(v / lsb) for v in w1]
    want2 = [round_away(v / lsb) for v in w2]
    send_truth(sim, SENSOR_ID, GYRO, w1)
    sim.run_us(latency_us + 3 * P100)
    assert list(read_xyz(sim)[0]) == want1
    tb = send_truth(sim, SENSOR_ID, GYRO, w2)
    t_ready = math.ceil(tb / P100) * P100 + latency_us
    prev_start = sim.t_us
    while True:
        t0 = sim.t_us
        xyz, _ = read_xyz(sim)
        if list(xyz) == want2:
            break
        # a burst may straddle the update: each axis old or new (BDU keeps each axis whole)
        assert all(v in (a, b) for v, a, b in zip(xyz, want1, want2)), (list(xyz), want1, want2)
        prev_start = t0
        sim.run_us(200)
        assert sim.t_us < t_ready + 20_000, "the step never arrived"
    seen_end = sim.t_us
    print(f"\nL3GD20H latency {latency_us} us: step at {tb:.0f} us, due {t_ready:.0f} us, "
          f"first seen by the burst {prev_start:.0f}..{seen_end:.0f} us")
    # never before it is due; seen by the first burst that starts after it is due (+ ~0.3 ms of
    # publication delay, a 0.2 ms pause and a ~1 ms burst). One sample off would be 10 ms off.
    assert seen_end >= t_ready
    assert prev_start <= t_ready + 1500
