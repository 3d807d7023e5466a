"""Software sensors through the simulation (the firmware's sensor model, firmware/lib/sensor_model):
noise mean and standard deviation within statistical bounds at a fixed seed, quantisation (round half away
from zero, negatives included) and saturation exact at chosen inputs, a delayed sample readable exactly its
latency later, and the magnetometer reporting the simulated B_b."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config  # noqa: E402

from classhil.core import Simulation  # noqa: E402

SM_NEW, SM_OVERRUN, SM_STALE, SM_EMPTY = 0, 1, 2, 3
LSB = 2.0**-10                                   # rad/s, exact in float


def gyro_sim(omega_rad_s, **gyro):
    g = {"enabled": True, "lsb_dps": np.degrees(LSB), "odr_hz": 100.0, **gyro}
    cfg = base_config(sim={"env_every": 10**9}, sensors={"gyro": g},
                      spacecraft={"inertia_kg_m2": [0.03, 0.03, 0.01]},      # axisymmetric about z
                      attitude={"omega_rad_s": list(omega_rad_s)})
    return Simulation.from_dict(cfg)


def test_quantisation_rounds_half_away_from_zero_and_saturates():
    # omega = [2.5, -2.5, 0] LSB about the symmetric axes stays constant (omega parallel to J omega)
    sim = gyro_sim([2.5 * LSB, -2.5 * LSB, 0.0], count_min=-100, count_max=100)
    sim.step(1)
    st, c, t = sim.read_sensor("gyro")
    assert st == SM_NEW and t == 0 and list(c) == [3, -3, 0]
    sim = gyro_sim([150 * LSB, -150 * LSB, 0.0], count_min=-100, count_max=100)
    sim.step(1)
    assert list(sim.read_sensor("gyro")[1]) == [100, -100, 0]
    sim = gyro_sim([-0.49 * LSB, 0.51 * LSB, -1.5 * LSB], count_min=-100, count_max=100)   # not constant in z,
    sim.step(1)                                                                          # but sampled at t = 0
    assert list(sim.read_sensor("gyro")[1]) == [0, 1, -2]


def test_latency_exact():
    sim = gyro_sim([10 * LSB, 0, 0], latency_ms=20.0)
    for k in range(1, 80):
        sim.step(1)                                             # t = 5 ms * k; samples every 10 ms
        st, c, t = sim.read_sensor("gyro")
        now = sim.time_us
        if now < 20000:
            assert st == SM_EMPTY
        else:
            assert st in (SM_NEW, SM_STALE)
            assert t == (now - 20000) // 10000 * 10000          # the newest sample exactly 20 ms old
            assert now - t >= 20000


def test_noise_statistics_fixed_seed():
    sigma = np.radians(0.02)
    bias = np.radians(np.array([0.05, -0.03, 0.01]))
    w = np.array([0.002, -0.001, 0.0])
    sim = gyro_sim(w, lsb_dps=1e-5, noise_std_dps=[0.02] * 3, bias_dps=np.degrees(bias).tolist(), seed=42,
                   count_min=-2**31 + 1, count_max=2**31 - 1)
    lsb = np.radians(1e-5)
    errs = []
    assert sim.read_sensor("gyro")[0] == SM_NEW                # the sample at t = 0
    for _ in range(3000):
        sim.step(2)                                             # one new sample per 10 ms
        st, c, t = sim.read_sensor("gyro")
        assert st == SM_NEW
        errs.append(c * lsb - w - bias)
    e = np.array(errs)
    n = len(e)
    mean, std = e.mean(axis=0), e.std(axis=0, ddof=1)
    print(f"gyro noise: mean {mean} rad/s (bound {4 * sigma / np.sqrt(n):.2e}), std {std} (sigma {sigma:.3e})")
    assert np.all(np.abs(mean) < 4 * sigma / np.sqrt(n))
    assert np.all(np.abs(std / sigma - 1) < 4 / np.sqrt(2 * n))
    # the same seed gives the same sequence
    sim2 = gyro_sim(w, lsb_dps=1e-5, noise_std_dps=[0.02] * 3, bias_dps=np.degrees(bias).tolist(), seed=42,
                    count_min=-2**31 + 1, count_max=2**31 - 1)
    sim2.step(2)
    sim3 = gyro_sim(w, lsb_dps=1e-5, noise_std_dps=[0.02] * 3, bias_dps=np.degrees(bias).tolist(), seed=42,
                    count_min=-2**31 + 1, count_max=2**31 - 1)
    sim3.step(2)
    assert list(sim2.read_sensor("gyro")[1]) == list(sim3.read_sensor("gyro")[1])


def test_magnetometer_reports_simulated_field():
    cfg = base_config(sensors={"mag": {"enabled": True, "lsb_nt": 1.0, "odr_hz": 0.0,
                                       "count_min": -10**6, "count_max": 10**6}},
                      attitude={"q": [0.9, 0.1, -0.3, 0.2], "omega_deg_s": [1, -2, 3]})
    sim = Simulation.from_dict(cfg)
    for _ in range(20):
        sim.step(37)
        st, c, t = sim.read_sensor("mag")
        assert st in (SM_NEW, SM_OVERRUN) and t == sim.time_us
        assert np.max(np.abs(c * 1e-9 - sim.b_body)) <= 0.5e-9 * (1 + 1e-3) + 1e-13
    with pytest.raises(ValueError, match="not enabled"):
        sim.read_sensor("gyro")
