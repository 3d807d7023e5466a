"""End to end: classrt in real time with an EXTERNAL flight computer on a serial link.

Two pseudo-terminals joined back to back by a thread (a null-modem cable between two serial ports):
classrt opens one as its fc link ([[devices]] role "fc"), the flight-computer emulator runs as a separate
process on the other (`python -m classhil.fsw --serial PORT`) exactly as a real flight computer would: it
answers the host's pre-run HELLO probe as fc, takes its simulation time from classrt's SENSOR frames, runs
the CAPSat 7 s cycle in real time and sends ACTUATOR frames; `classhil run --realtime` is the controller.

References (the paper's closed-loop test, Figures 9 and 10; Euler's equations):
  * the commanded dipole over each cycle: zero for the 2.4 s of sensing, six coils on 0.2 s apart
    (+X, +Y, +Z, -X, -Y, -Z, each half of its axis), a 0.5 s hold, six coils off 0.2 s apart;
  * the loop closed with the right sign: the rotational kinetic energy E = 1/2 omega.J omega falls, and
    dE/dt = omega.T (J omega' = T - omega x J omega), so its change equals the integral of the torque
    power; the magnetorquers' share T_mtq.omega alone must match it within 10 %.
"""
import json
import os
import select
import subprocess
import sys
import threading
import time
import tty

import numpy as np
import pytest

from classhil import protocol as P
from classhil.cli import main
from classhil.log.reader import iter_messages, read_states
from classhil.paths import EXAMPLES_DIR, REPO_ROOT

DURATION_S = 22.0           # three 7 s cycles (the third ends at 21 s)
T_CYCLE = 7.0
DT = 0.05                   # sim.dt_s of the detumble example: STATE every step in real time
# Timing tolerance of a coil switch as seen in STATE: a command reaches classrt a few ms after the
# flight computer's clock says the event is due (pty hops, the 1 ms I/O poll, a busy 2-core machine),
# and is applied at the start of the next 50 ms step; the STATE at the end of that step shows it. One
# step of quantisation plus up to one step of delivery latency: +-0.1 s around the nominal time.
T_TOL = 0.1


class PtyBridge:
    """Two pseudo-terminals joined back to back (a null-modem cable). Bytes written to one slave come
    out of the other; a slave nobody reads keeps what it received until its input queue is full, then
    bytes are dropped, as on a UART with no reader. This object keeps both slaves open, so the line
    never hangs up when a program opens and closes its end (the probe, then classrt)."""

    def __init__(self):
        self.m1, self.s1 = os.openpty()
        self.m2, self.s2 = os.openpty()
        for fd in (self.s1, self.s2):
            tty.setraw(fd)                 # no echo, no line editing, before anyone opens the ports
        for fd in (self.m1, self.m2):
            os.set_blocking(fd, False)
        self.port_rt, self.port_fc = os.ttyname(self.s1), os.ttyname(self.s2)
        self.bytes = {"to_fc": 0, "to_rt": 0}
        self._stop = False
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        peer = {self.m1: (self.m2, "to_fc"), self.m2: (self.m1, "to_rt")}
        while not self._stop:
            r, _, _ = select.select([self.m1, self.m2], [], [], 0.05)
            for fd in r:
                try:
                    data = os.read(fd, 4096)
                except (BlockingIOError, OSError):
                    continue
                out, name = peer[fd]
                try:
                    os.write(out, data)
                    self.bytes[name] += len(data)
                except (BlockingIOError, OSError):
                    pass                   # the other end's input queue is full: lost, as on a real line

    def close(self):
        self._stop = True
        self._t.join(1.0)
        for fd in (self.m1, self.s1, self.m2, self.s2):
            os.close(fd)


def _config(tmp_path, port, duration_s=DURATION_S):
    text = (EXAMPLES_DIR / "capsat_detumble.toml").read_text()
    text = text.replace("duration_min = 190", f"duration_s = {duration_s}")
    text = text.replace('kind = "emulator"', 'kind = "external"\nport = "fc"')
    text += f'\n[[devices]]\nname = "fc"\nport = "{port}"\nrole = "fc"\n'
    p = tmp_path / "external_fc.toml"
    p.write_text(text)
    return p


def _line_within(stream, timeout_s):
    if not select.select([stream], [], [], timeout_s)[0]:
        return f"(no output within {timeout_s:g} s)"
    return stream.readline()


@pytest.fixture(scope="module")
def external_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("extfc")
    bridge = PtyBridge()
    cfg = _config(tmp, bridge.port_rt)
    fc_dir = tmp / "fc"
    fc_dir.mkdir()
    fc = subprocess.Popen([sys.executable, "-m", "classhil.fsw", "--serial", bridge.port_fc, "--config", str(cfg),
                           "--csv", str(fc_dir / "fsw.csv"), "--log", str(fc_dir / "fsw.chp"),
                           "--result", str(fc_dir / "fsw_result.json"), "--wait", "45"],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        first = _line_within(fc.stdout, 20.0)      # its imports done, it serves its port
        assert "waiting for the run" in first, first
        out = tmp / "run"
        t0 = time.monotonic()
        host = subprocess.run([sys.executable, "-m", "classhil.cli", "run", str(cfg), "--realtime", "--out",
                               str(out), "-q"], cwd=REPO_ROOT, capture_output=True, text=True, timeout=55)
        wall = time.monotonic() - t0
        fc_out, _ = fc.communicate(timeout=15)
        fc_out = first + fc_out
    finally:
        if fc.poll() is None:
            fc.kill()
            fc.wait()
        bridge.close()
    print(host.stdout, host.stderr, fc_out, sep="\n")
    return {"out": out, "fc_dir": fc_dir, "host": host, "fc_rc": fc.returncode, "fc_out": fc_out,
            "wall": wall, "bridge": dict(bridge.bytes), "cfg": cfg}


def test_run_completes_with_the_external_flight_computer(external_run):
    r = external_run
    assert r["host"].returncode == 0, r["host"].stderr
    assert r["fc_rc"] == 0, r["fc_out"]
    s = json.loads((r["out"] / "summary.json").read_text())
    assert s["fsw"] == "external" and s["lockstep"] is False and "error" not in s
    assert s["duration_s"] == pytest.approx(DURATION_S, abs=DT)
    assert s["frames_rejected"] == 0
    # the fc link stayed alive (HEARTBEATs between coil commands) and no coil command timed out
    lost = [m.detail for m in iter_messages(r["out"] / "telemetry.chp", {"EVENT"})
            if m.kind in (int(P.ENUMS["event_kind"]["link_loss"]), int(P.ENUMS["event_kind"]["protocol_error"]))]
    assert not lost, lost
    assert (r["out"] / "plots").is_dir() and any((r["out"] / "plots").glob("*.png"))
    print(f"external fc run: {s['duration_s']:.2f} s simulated in {r['wall']:.1f} s wall (classhil run), "
          f"{s['deadline_misses']} deadline misses; bridge bytes {r['bridge']}")


def test_probe_and_sensor_frames_reached_the_flight_computer(external_run):
    r = external_run
    res = json.loads((r["fc_dir"] / "fsw_result.json").read_text())
    # the host's pre-run probe: a HELLO as controller from `classhil-devices`, answered as fc
    hellos = [m for m in iter_messages(r["fc_dir"] / "fsw.chp", {"HELLO"})]
    probes = [m for m in hellos if m.node_name == "classhil-devices"]
    answers = [m for m in hellos if m.role == int(P.ENUMS["role"]["fc"]) and m.node_name == "classhil-fsw"]
    assert probes and answers and res["fsw_hello_answers"] >= 1
    # SENSOR frames: magnetometer and gyroscope at 5 Hz each over the whole run
    sensors = list(iter_messages(r["fc_dir"] / "fsw.chp", {"SENSOR"}))
    kinds = {m.kind for m in sensors}
    assert kinds == {int(P.ENUMS["sensor_kind"]["magnetometer"]), int(P.ENUMS["sensor_kind"]["gyroscope"])}
    assert res["fsw_sensor_frames"] == len(sensors) >= 0.9 * 2 * 5 * DURATION_S
    # it never acted as the controller, and classrt refused none of its frames
    sent_ids = {m.SPEC.id for m in iter_messages(r["fc_dir"] / "fsw.chp")
                if type(m).__name__ in ("START", "STOP", "STEP", "CONFIG_CHUNK")}
    assert not sent_ids and res["fsw_nacks"] == 0
    assert res["fsw_cycles"] == 3 and res["fsw_error"] is None
    assert res["fsw_actuator_frames"] == 3 * 12
    print(f"fc: {len(sensors)} SENSOR frames, {len(probes)} probe HELLO(s), {res['fsw_cycles']} cycles, "
          f"end: {res['fsw_end']}")


def _levels(m):
    """The 13 dipole levels of a cycle: zero, six coils on one by one, six off in the same order."""
    half = 0.5 * np.asarray(m)
    counts = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [2, 1, 1], [2, 2, 1], [2, 2, 2],
              [1, 2, 2], [1, 1, 2], [1, 1, 1], [0, 1, 1], [0, 0, 1], [0, 0, 0]]
    switch = [2.4 + 0.2 * k for k in range(6)] + [3.9 + 0.2 * k for k in range(6)]
    return [np.array(c) * half for c in counts], switch


def test_commanded_dipole_staircase_every_cycle(external_run):
    r = external_run
    cols, _ = read_states(r["out"])
    t = cols["time_s"]
    M = np.stack([cols[f"m_cmd_{a}"] for a in "xyz"], axis=1)
    import csv
    rows = list(csv.DictReader(open(r["fc_dir"] / "fsw.csv")))
    assert [float(x["time_s"]) for x in rows] == pytest.approx([2.4, 9.4, 16.4])
    worst = 0.0
    for c, row in enumerate(rows):
        t0 = c * T_CYCLE
        m = np.array([float(row[f"m_cmd_{a}"]) for a in "xyz"])
        assert np.all(np.abs(m) > 1e-3), m          # B-dot while tumbling: every axis driven
        levels, switch = _levels(m)
        sel = (t > t0) & (t <= t0 + T_CYCLE)
        tc, Mc = t[sel] - t0, M[sel]
        i = 0
        for k, (lvl, ts) in enumerate(zip(levels[1:], switch)):
            # the first STATE showing level k+1; it closes the step in which the command was applied
            j = next((n for n in range(i, len(tc)) if np.allclose(Mc[n], lvl, rtol=1e-5, atol=1e-7)), None)
            assert j is not None, f"cycle {c}: level {k + 1} {lvl} never seen"
            assert np.allclose(Mc[i:j], levels[k], rtol=1e-5, atol=1e-7), f"cycle {c}: not a staircase before {k + 1}"
            applied = tc[j] - DT
            assert abs(applied - ts) <= T_TOL, f"cycle {c}: switch {k} at {applied:.3f} s, nominal {ts:.1f} s"
            worst = max(worst, abs(applied - ts))
            i = j
        assert np.all(Mc[i:] == 0), f"cycle {c}: dipole not zero after the last coil off"
    print(f"staircase: 3 cycles x 12 switches, worst timing error {worst * 1e3:.0f} ms (tolerance {T_TOL * 1e3:.0f} ms)")


def test_energy_falls_by_the_magnetorquer_work(external_run):
    r = external_run
    cols, _ = read_states(r["out"])
    t = cols["time_s"]
    w = np.stack([cols[f"omega_b_{a}"] for a in "xyz"], axis=1)
    # the uniform 3U box of the example: J = m/12 diag(b^2 + c^2, a^2 + c^2, a^2 + b^2)
    a, b, c, mass = 0.1, 0.1, 0.3405, 4.0
    J = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    from classhil.core import Simulation
    from classhil.run.configure import load_run_config
    assert np.allclose(np.diag(Simulation.from_flat(load_run_config(r["cfg"]).flat).inertia), J, rtol=1e-9)
    E = 0.5 * np.sum(J * w * w, axis=1)

    def work(names):
        T = sum(np.stack([cols[f"{n}_{a}"] for a in "xyz"], axis=1) for n in names)
        p = np.sum(T * w, axis=1)
        return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))
    dE = float(E[-1] - E[0])
    W_mtq = work(["torque_ctrl_b"])
    W_all = work(["torque_ctrl_b", "torque_gg_b", "torque_aero_b", "torque_srp_b", "torque_res_b"])
    print(f"energy: E {E[0]:.4e} -> {E[-1]:.4e} J, dE {dE:.4e} J; magnetorquer work {W_mtq:.4e} J "
          f"({(W_mtq - dE) / abs(dE) * 100:+.2f} %), all torques {W_all:.4e} J ({(W_all - dE) / abs(dE) * 100:+.2f} %)")
    assert dE < 0 and W_mtq < 0                      # B-dot takes energy out: the sign is right
    assert abs(W_mtq - dE) <= 0.10 * abs(dE)
    assert abs(W_all - dE) <= 0.02 * abs(dE)     # the rest: integration of 50 ms samples


def test_probe_of_a_silent_port_fails_clearly_and_starts_nothing(tmp_path, capsys):
    bridge = PtyBridge()                              # nothing on the flight computer's end
    try:
        cfg = _config(tmp_path, bridge.port_rt)
        out = tmp_path / "run"
        assert main(["run", str(cfg), "--realtime", "--out", str(out), "-q"]) == 2
    finally:
        bridge.close()
    err = capsys.readouterr().err
    assert "devices[0].port" in err and bridge.port_rt in err and "no answer" in err and "fc" in err, err
    assert not out.exists()


def test_lockstep_with_an_external_flight_computer_is_refused(tmp_path, capsys):
    cfg = _config(tmp_path, "/dev/ttyclasshil-none")
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--lockstep", "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert 'fsw.kind = "external"' in err and "--realtime" in err and "lockstep" in err
    assert not out.exists()                           # refused before the ports are even looked at
    # without a mode flag an external flight computer runs in real time; the emulator examples stay lockstep
    from classhil.run.configure import load_run_config
    from classhil.run.runner import _run_mode
    assert _run_mode(load_run_config(cfg), None, "local") is False
    assert _run_mode(load_run_config(EXAMPLES_DIR / "capsat_detumble.toml"), None, "local") is True


def test_serial_fc_link_hello_clock_and_end(tmp_path):
    """The link on its own against a pty peer that behaves as classrt does: it answers every HELLO with a
    HELLO (so a naive 'answer every HELLO' would ping-pong), sends SENSOR frames, then goes quiet."""
    from classhil.fsw.links import SensorScale
    from classhil.fsw.serial_fc import HELLO_ECHO_S, RunEnded, SerialFcLink
    from classhil.run.session import SerialStream, Session
    master, slave = os.openpty()
    tty.setraw(slave)
    dec = P.FrameDecoder()
    got = []

    def peer_read(for_s):
        end = time.monotonic() + for_s
        while time.monotonic() < end:
            if select.select([master], [], [], 0.02)[0]:
                for m in dec.feed(os.read(master, 4096)):
                    got.append(m)
                    if type(m).__name__ == "HELLO":    # classrt's rule: echo the role back
                        os.write(master, P.encode_frame(P.HELLO(protocol_version=P.PROTOCOL_VERSION, role=m.role,
                                                                node_name="classrt", spec_digest=P.SPEC_DIGEST)))
    hello = P.encode_frame(P.HELLO(protocol_version=P.PROTOCOL_VERSION, role=0, node_name="classhil-devices",
                                   spec_digest=P.SPEC_DIGEST))
    link = SerialFcLink(Session(SerialStream(os.ttyname(slave), 115200)), SensorScale(1e-9, 1e-4), silence_s=0.5)
    try:
        peer = threading.Thread(target=peer_read, args=(2.0 + HELLO_ECHO_S,))
        peer.start()
        os.write(master, hello)
        for _ in range(25):                               # 2.5 s of serving the link
            link.pump(0.1)
        peer.join()
        hellos = [m for m in got if type(m).__name__ == "HELLO"]
        beats = [m for m in got if type(m).__name__ == "HEARTBEAT"]
        assert len(hellos) == 1 and hellos[0].role == int(P.ENUMS["role"]["fc"]) and link.n_hello == 1
        assert len(beats) >= 2 and all(b.state == int(P.ENUMS["run_state"]["idle"]) for b in beats)
        # the clock: set by SENSOR header times, extrapolated, never backwards
        sensor = lambda t_us: P.encode_frame(P.SENSOR(sensor_id=0, kind=0, status=0, raw=[100, -200, 300],  # noqa: E731
                                                      sample_time_us=t_us, time_us=t_us))
        os.write(master, sensor(5_000_000))
        link.pump(0.1)
        t1 = link.t_us
        assert 5_000_000 <= t1 < 5_300_000
        os.write(master, sensor(4_950_000))               # an older stamp does not move the clock back (held)
        link.pump(0.05)
        assert link.t_us >= t1
        assert list(link.read_mag(0)) == pytest.approx([100e-9, -200e-9, 300e-9])
        link.advance(link.t + 0.2)                        # real time: about 0.2 s of wall clock
        with pytest.raises(RunEnded, match="stopped sending"):
            for _ in range(20):
                link.pump(0.1)
    finally:
        link.s.close()
        os.close(master)
        os.close(slave)


def test_stand_in_stops_on_sigterm_and_keeps_its_result(tmp_path):
    """Waiting for a run that never comes, the stand-in exits cleanly on SIGTERM (status 130)."""
    import signal
    bridge, fc = PtyBridge(), None
    try:
        cfg = _config(tmp_path, bridge.port_rt)
        res = tmp_path / "fc.json"
        fc = subprocess.Popen([sys.executable, "-m", "classhil.fsw", "--serial", bridge.port_fc, "--config", str(cfg),
                               "--result", str(res)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert "waiting for the run" in _line_within(fc.stdout, 20.0)
        fc.send_signal(signal.SIGTERM)
        fc.communicate(timeout=10)
    finally:
        if fc is not None and fc.poll() is None:
            fc.kill()
            fc.wait()
        bridge.close()
    assert fc.returncode == 130
    r = json.loads(res.read_text())
    assert r["fsw_interrupted"] is True and r["fsw_cycles"] == 0 and r["fsw_sensor_frames"] == 0
