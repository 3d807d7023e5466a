"""Sensor faults scheduled in the configuration ([[sensors.gyro.faults]], [[sensors.mag.faults]]), applied by
chl_sim_step through the firmware's sensor model (sm_fault_command) at their simulation times.

Reference: the same run without faults (the model draws the same Gaussians with or without faults, so a
sample outside every window must be identical, count for count) and a noise-free run for the noise gain.
Each kind must change exactly the samples whose sampling instant lies in its window [t_start, t_start + dur).
"""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config  # noqa: E402

from classhil import config  # noqa: E402
from classhil.config import ConfigError  # noqa: E402
from classhil.core import Simulation  # noqa: E402

SM_NEW, SM_OVERRUN, SM_DROPOUT = 0, 1, 4
LSB_DPS = 1e-4                                   # fine LSB: quantisation far below the noise
NOISE_DPS = 0.05
W_Z = 0.05                                       # rad/s about the symmetry axis: constant truth
GYRO_FAULTS = [
    {"kind": "stuck", "t_start_s": 0.100, "duration_s": 0.050, "axes": "z", "value_dps": [0.0, 0.0, 1.0]},
    {"kind": "bias_step", "t_start_s": 0.200, "duration_s": 0.060, "axes": "xy", "bias_step_dps": [0.5, -0.25, 9.0]},
    {"kind": "noise_increase", "t_start_s": 0.300, "duration_s": 0.200, "axes": "xy", "factor": 10.0},
    {"kind": "dropout", "t_start_s": 0.600, "duration_s": 0.050},
    {"kind": "stuck", "t_start_s": 0.700, "duration_s": 0.050, "axes": "x"},        # no value: frozen
]
WINDOWS = {i: (round(f["t_start_s"] * 1e6), round((f["t_start_s"] + f["duration_s"]) * 1e6))
           for i, f in enumerate(GYRO_FAULTS)}


def _run(noise=True, faults=(), mag_faults=(), steps=170):
    gyro = {"enabled": True, "lsb_dps": LSB_DPS, "odr_hz": 100.0, "seed": 7,
            "noise_std_dps": [NOISE_DPS if noise else 0.0] * 3, "faults": list(faults)}
    mag = {"enabled": True, "odr_hz": 100.0, "seed": 3, "noise_std_nt": [50.0] * 3, "faults": list(mag_faults)}
    sim = Simulation.from_dict(base_config(sim={"env_every": 1}, sensors={"gyro": gyro, "mag": mag},
                                           spacecraft={"inertia_kg_m2": [0.03, 0.03, 0.01]},
                                           attitude={"omega_rad_s": [0.0, 0.0, W_Z]}))
    out = {"gyro": {}, "mag": {}}, {"gyro": [], "mag": []}
    for _ in range(steps):
        sim.step(1)
        for name in ("gyro", "mag"):
            st, c, t = sim.read_sensor(name)
            out[1][name].append((sim.time_us, st))
            if st in (SM_NEW, SM_OVERRUN):
                out[0][name][t] = c
    return out


def _in(t, i):
    return WINDOWS[i][0] <= t < WINDOWS[i][1]


def test_each_gyro_fault_kind_changes_exactly_its_window():
    nom, _ = _run()
    ref, _ = _run(noise=False)
    flt, status = _run(faults=GYRO_FAULTS)
    nom, ref, flt = nom["gyro"], ref["gyro"], flt["gyro"]
    assert len(nom) == 170 // 2 + 1 and all(t % 10000 == 0 for t in nom)
    lsb = LSB_DPS
    for t, c in nom.items():
        f = flt.get(t)
        if _in(t, 3):                                             # dropout: no sample produced at all
            assert f is None, t
            continue
        assert f is not None, t
        if _in(t, 0):                                             # stuck z at 1 deg/s, x and y untouched
            assert f[2] == round(1.0 / lsb) and list(f[:2]) == list(c[:2]), t
        elif _in(t, 1):                                           # bias step on x, y only (z's 9 is masked)
            d = f - c
            assert abs(d[0] - 0.5 / lsb) <= 1 and abs(d[1] + 0.25 / lsb) <= 1 and d[2] == 0, (t, d)
        elif _in(t, 2):                                           # the same Gaussians, ten times larger on x, y
            assert np.all(np.abs((f - ref[t])[:2] - 10 * (c - ref[t])[:2]) <= 12), t
            assert f[2] == c[2] and np.all(np.abs(c - ref[t])[:2] > 0)
        elif _in(t, 4):                                           # x frozen at the last sample before 0.7 s
            assert f[0] == flt[690000][0] and list(f[1:]) == list(c[1:]), t
        else:
            assert list(f) == list(c), t                          # outside every window: identical
    # the dropout is visible to the reader during its window, and the first sample after it is at its end
    drop = [now for now, st in status["gyro"] if st == SM_DROPOUT]
    assert drop and min(drop) >= WINDOWS[3][0] and max(drop) < WINDOWS[3][1], drop
    assert min(t for t in flt if t >= WINDOWS[3][0]) == WINDOWS[3][1]
    # the magnetometer, untouched by gyro faults, is identical
    assert all(list(_run(faults=GYRO_FAULTS)[0]["mag"][t]) == list(v) for t, v in _run()[0]["mag"].items())


def test_mag_bias_step_in_nanotesla_and_back_to_nominal():
    lsb_t = 1e-4 / 6842.0
    nom, _ = _run()
    flt, _ = _run(mag_faults=[{"kind": "bias_step", "t_start_s": 0.1, "duration_s": 0.1,
                               "bias_step_nt": [1000.0, 0.0, -500.0]}])
    for t, c in nom["mag"].items():
        d = flt["mag"][t] - c
        if 100000 <= t < 200000:
            assert abs(d[0] - 1000e-9 / lsb_t) <= 1 and d[1] == 0 and abs(d[2] + 500e-9 / lsb_t) <= 1, (t, d)
        else:
            assert not d.any(), (t, d)


def test_flat_keys_and_c_checks():
    doc = base_config(sensors={"gyro": {"enabled": True, "faults": GYRO_FAULTS[:2]}})
    flat = config.to_flat(doc)
    assert "sensors.gyro_fault_kind = [1.0, 2.0]" in flat and "sensors.gyro_fault_axes = [4.0, 3.0]" in flat
    assert f"sensors.gyro_fault_value = [0.0, 0.0, {math.radians(1.0)!r}" in flat
    from classhil._cffi import load
    ffi, lib = load("_core")
    cfg, err = ffi.new("chl_sim_config_t *"), ffi.new("char[512]")
    for edit, key in [("sensors.gyro_fault_kind = [1.0, 7.0]", "sensors.gyro_fault_kind[1]: must be 1 (stuck)"),
                      ("sensors.gyro_fault_axes = [0.0, 3.0]", "sensors.gyro_fault_axes[0]: must be an axis mask"),
                      ("sensors.gyro_fault_t_start_s = [0.1, 0.12]", "sensors.gyro_fault_t_start_s[1]: overlaps"),
                      ("sensors.gyro_fault_duration_s = [0.05]", "sensors.gyro_fault_duration_s: 1 rows"),
                      ("sensors.gyro_enabled = false", "sensors.gyro_fault_kind: faults scheduled on a disabled")]:
        k = edit.split(" = ")[0]
        if k == "sensors.gyro_fault_t_start_s":   # make both stuck
            text = flat.replace("sensors.gyro_fault_kind = [1.0, 2.0]", "sensors.gyro_fault_kind = [1.0, 1.0]")
        else:
            text = flat
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(k + " ")) + "\n" + edit + "\n"
        assert lib.chl_config_parse(text.encode(), cfg, err, 512) != 0
        assert key in ffi.string(err).decode(), ffi.string(err).decode()


@pytest.mark.parametrize("fault,key,words", [
    ({"kind": "frozen", "t_start_s": 1}, "sensors.gyro.faults[0].kind", ["'stuck', 'bias_step'"]),
    ({"kind": "stuck", "t_start_s": -1}, "sensors.gyro.faults[0].t_start_s", ["in [0.0"]),
    ({"kind": "dropout"}, "sensors.gyro.faults[0].t_start_s", ["missing"]),
    ({"kind": "bias_step", "t_start_s": 1}, "sensors.gyro.faults[0].bias_step_dps", ["missing"]),
    ({"kind": "noise_increase", "t_start_s": 1, "bias_step_dps": [1, 2, 3], "factor": 2},
     "sensors.gyro.faults[0].bias_step_dps", ["not a parameter of kind 'noise_increase'"]),
    ({"kind": "stuck", "t_start_s": 1, "axes": "xw"}, "sensors.gyro.faults[0].axes", ["subset of 'xyz'"]),
    ({"kind": "dropout", "t_start_s": 1, "duration_s": 0}, "sensors.gyro.faults[0].duration_s", ["> 0"]),
    ({"kind": "dropout", "t_start_s": 1, "colour": 0}, "sensors.gyro.faults[0].colour", ["unknown key"]),
])
def test_python_errors_name_the_key(fault, key, words):
    with pytest.raises(ConfigError) as e:
        config.to_flat(base_config(sensors={"gyro": {"enabled": True, "faults": [fault]}}))
    assert e.value.key == key, str(e.value)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_python_overlap_and_disabled_sensor():
    two = [{"kind": "dropout", "t_start_s": 1, "duration_s": 2}, {"kind": "dropout", "t_start_s": 2.5}]
    with pytest.raises(ConfigError, match=r"^sensors\.gyro\.faults\[1\]\.t_start_s: the window overlaps"):
        config.to_flat(base_config(sensors={"gyro": {"enabled": True, "faults": two}}))
    # different kinds may overlap; windows of one kind may touch
    two[1]["kind"] = "stuck"
    config.to_flat(base_config(sensors={"gyro": {"enabled": True, "faults": two}}))
    two[1] = {"kind": "dropout", "t_start_s": 3.0}
    config.to_flat(base_config(sensors={"gyro": {"enabled": True, "faults": two}}))
    with pytest.raises(ConfigError, match=r"^sensors\.mag\.faults: faults scheduled on a disabled sensor"):
        config.to_flat(base_config(sensors={"mag": {"faults": two}}))


def test_back_to_back_windows_between_steps_keep_each_sample_in_its_own_window():
    # A ends (and B starts) at 122.5 ms, between two 5 ms steps; the 120 ms sample is produced only at the
    # 125 ms step (nobody reads before), yet must carry A's value: chl_sim_step pushes the held truth at
    # 122.5 ms before commanding B.
    lsb = LSB_DPS
    faults = [{"kind": "stuck", "t_start_s": 0.1, "duration_s": 0.0225, "axes": "z", "value_dps": [0, 0, 1.0]},
              {"kind": "stuck", "t_start_s": 0.1225, "duration_s": 0.05, "axes": "z", "value_dps": [0, 0, 2.0]}]
    gyro = {"enabled": True, "lsb_dps": lsb, "odr_hz": 100.0, "latency_ms": 20.0, "faults": faults}
    sim = Simulation.from_dict(base_config(sensors={"gyro": gyro}, spacecraft={"inertia_kg_m2": [0.03, 0.03, 0.01]},
                                           attitude={"omega_rad_s": [0.0, 0.0, W_Z]}))
    sim.step(28)                                                  # 140 ms: newest readable sample is 120 ms
    st, c, t = sim.read_sensor("gyro")
    assert t == 120000 and c[2] == round(1.0 / lsb), (t, c)
    sim.step(2)                                                   # 150 ms: the 130 ms sample, in B
    st, c, t = sim.read_sensor("gyro")
    assert t == 130000 and c[2] == round(2.0 / lsb), (t, c)
    sim.step(10)                                                  # 200 ms: 180 ms, after B: the truth again
    st, c, t = sim.read_sensor("gyro")
    assert t == 180000 and c[2] == round(np.degrees(W_Z) / lsb), (t, c)
