"""Firmware in the loop, the paper's cage path: classrt --lockstep drives the REAL helmholtz sketch
(build/firmware/helmholtz.elf, cycle-accurate under simavr, firmware/sim) through a pty, with a calibration and a
cage orientation it uploads and applies itself ([helmholtz] -> rt_core/app/cage.c).

The test is the controller and the wire (as test_classrt_fw_loop.py): it STEPs classrt by 5 ms, runs the
simulated ATmega328P for the same 5 ms, and moves the bytes both ways. Three coils are simulated as R-L circuits
behind H-bridges with Hall current sensors (firmware/sim/harness/coil.c, the model of test_fw_sim_helmholtz.py).
What classrt sends while the board boots is lost, as on an Uno: the board gets the calibration because classrt
answers its boot HELLO with HELMHOLTZ_CAL.

Reference: classrt's own STATE B_b of each step, and the configuration: the coil currents must be
i = K^-1 (C B_b - B_offset), i.e. the field in the cage K i + B_offset is the simulated field in cage axes.
Tolerance: 3 counts of the current sensor's 10-bit ADC (5 A / 512 counts = 9.8 mA each), the loop's accuracy:
it regulates on whole ADC counts (+-0.5 count quantisation), its 8-bit PWM moves the steady current in steps of
V / (255 R) = 11.8 mA (about 1.2 counts), and the PI dithers between neighbouring duties; the same bound as the
sketch's own test (test_fw_sim_helmholtz.py)."""
import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "firmware" / "sim" / "py"))
from _sim_common import base_config  # noqa: E402
from classrt_util import Classrt, Client  # noqa: E402
from classrt_util import build as build_classrt  # noqa: E402
from classhil_simavr import FirmwareSim  # noqa: E402
from classhil_simavr import build as build_firmware  # noqa: E402
from test_classrt_fw_loop import Wire  # noqa: E402

from classhil import config  # noqa: E402
from classhil.protocol import (HELLO, HELMHOLTZ_CAL, HELMHOLTZ_SETPOINT, HELMHOLTZ_STATUS, STEP, STOP,  # noqa: E402
                               FrameDecoder)

R, L, V = 4.0, 0.010, 12.0              # ohm, henry, volt (tau = 2.5 ms), as test_fw_sim_helmholtz.py
ADC_A = 5.0 / 512                       # A per count of the current sensor (the sketch's default scaling)
TOL_A = 3 * ADC_A
K = np.diag([2.0e-4, 2.5e-4, 3.0e-4])  # T/A
B_OFF = np.array([-120e-6, 90e-6, -150e-6])   # T, cage axes: currents of 0.3 .. 1 A, inside i_max = 2 A
DT = 5_000                              # us
T_SETTLE, T_END = 200_000, 400_000      # 0 -> 1 A at the 20 A/s slew limit is 50 ms; the PI settles < 150 ms


def cage_axes():
    """A cage rotated 30 deg about body z, then 120 deg about the new x: no axis along a body axis."""
    a, b = np.radians(30.0), np.radians(120.0)
    Rz = np.array([[np.cos(a), np.sin(a), 0], [-np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(b), np.sin(b)], [0, -np.sin(b), np.cos(b)]])
    return Rx @ Rz


C = cage_axes()


@pytest.fixture(scope="module", autouse=True)
def _build():
    build_classrt()
    build_firmware("helmholtz")


def run_config(device):
    doc = base_config()
    doc["devices"] = [{"name": "cage", "port": device, "role": "helmholtz"}]
    doc["helmholtz"] = {"cage_axes": C.tolist(), "k_t_per_a": K.tolist(), "b_offset_ut": list(B_OFF * 1e6)}
    return config.to_flat(doc)


def test_classrt_drives_the_real_cage_sketch_to_the_field_in_cage_axes(tmp_path):
    wire = Wire()
    rt = Classrt(tmp_path, ["--lockstep", "--port", "0"], run_config(wire.path))
    try:
        with FirmwareSim("helmholtz", pins={"D2": 1}) as sim:       # D2 high: no H-bridge fault
            for axis, (pwm, d, adc) in enumerate([("D9", "D7", 0), ("D10", "D8", 1), ("D3", "D4", 2)]):
                sim.coil(axis, pwm=pwm, dir=d, dir_invert=1, adc=adc, r=R, l=L, v=V, mv_per_a=500, zero_mv=2500)
            sim.adc(3, V / 4.0 * 1000)                               # 12 V supply through the 4:1 divider
            _run(rt, wire, sim)
    finally:
        rt.kill()
        wire.close()
    assert "link cage: cage calibration sent (HELMHOLTZ_CAL) after its HELLO" in rt.stderr(), rt.stderr()


def _run(rt, wire, sim):
    c = Client(rt.port)
    c.recv("HELLO")
    _, at_open = wire.read(until=lambda ms: any(isinstance(m, HELMHOLTZ_CAL) for m in ms))   # lost: booting
    sim.run_us(20_000)                                               # boot: setup(), HELLO
    hello = sim.uart_recv()
    assert any(isinstance(m, HELLO) for m in FrameDecoder().feed(hello))
    wire.write(hello)
    data, msgs = wire.read(until=lambda ms: any(isinstance(m, HELMHOLTZ_CAL) for m in ms))
    sim.uart_send(data)
    offset = sim.t_us                                                # simulated AVR time at classrt's t = 0
    status_dec = FrameDecoder()
    status, worst, checked = [], np.zeros(3), 0
    i_want_seen = []
    t = 0
    while t < T_END:
        t += DT
        c.send(STEP(t_us=t))
        assert c.recv("STEP_REPLY").t_us == t
        b_b = np.array(c.recv("STATE").B_b, dtype=float)
        data, _ = wire.read(until=lambda ms: any(isinstance(m, HELMHOLTZ_SETPOINT) and m.time_us == t for m in ms))
        sim.run_us(max(0.0, offset + t - sim.t_us))     # the board's clock up to classrt's t, then its setpoint
        back = sim.uart_recv()
        status += [m for m in status_dec.feed(back) if isinstance(m, HELMHOLTZ_STATUS)]
        wire.write(back)
        # the currents now follow the setpoint of the previous step (taken and converted since)
        i_meas = np.array(sim.coils()[0])
        sim.uart_send(data)
        if t > T_SETTLE:
            i_want = np.linalg.solve(K, C @ b_prev - B_OFF)
            err = np.abs(i_meas - i_want)
            assert np.all(err <= TOL_A), (t, i_meas, i_want)
            worst = np.maximum(worst, err)
            i_want_seen.append(i_want)
            checked += 1
        b_prev = b_b
    c.send(STOP(reason=0))
    assert rt.wait(10) == 0
    i_want_seen = np.array(i_want_seen)
    # the check discriminates: the body field without the rotation, or the board's default calibration
    # (1e-4 T/A, no offset: no HELMHOLTZ_CAL taken) would give currents far outside the tolerance
    unrotated = np.linalg.solve(K, b_prev - B_OFF)
    default_cal = C @ b_prev / 1e-4
    assert np.abs(unrotated - i_want_seen[-1]).max() > 3 * TOL_A
    assert np.abs(default_cal - i_want_seen[-1]).max() > 10 * TOL_A
    assert np.abs(i_want_seen).min() > 0.2
    late = [m for m in status if m.time_us > 0][-5:]
    assert late and all(m.fault_flags == 0 for m in late), [m.fault_flags for m in late]   # no watchdog, no clip
    print(f"\ncage in the loop: {checked} steps after {T_SETTLE / 1000:.0f} ms, currents {i_want_seen[-1]} A; "
          f"worst |i - K^-1 (C B_b - B_offset)| = {worst * 1000} mA (tolerance {TOL_A * 1000:.1f} mA)")
