"""`classhil run`: validate, start classrt (here or over ssh), drive it, log everything, summarise.

Order: the configuration is checked completely and classrt is found before the run directory is
written, so nothing starts half-way. Ctrl-C (or SIGTERM) stops the run cleanly: classrt is stopped
(and killed if it does not exit), the log and the emulator's records are kept, and the summary says
the run was interrupted.
"""
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

from classhil.fsw.links import SensorScale, SimLink

from . import rundir, target as tg
from .configure import load_run_config
from .progress import Progress, key_figures
from .session import Session, SessionError, SocketStream

LISTEN_RE = re.compile(r"listening on ([0-9.]+):(\d+)")


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def run(config_path, out=None, lockstep=None, target="local", duration_s=None, quiet=False, plots=True,
        classrt=None, rate=1.0):
    """lockstep: True, False (real time) or None: lockstep, except real time with hardware on a serial link
    (an external flight computer or any [[devices]])."""
    rc = load_run_config(config_path, duration_s)
    lockstep = _run_mode(rc, lockstep, target)
    t = tg.Target("inprocess") if target == "inprocess" else tg.parse_target(target)
    exe = classrt or (tg.default_classrt() if t.kind == "local" else "classrt")
    if t.kind == "local" and not (os.path.isfile(exe) and os.access(exe, os.X_OK)):
        raise ValueError(f"classrt not found at {exe} (build it: make -C rt_core, or give --classrt PATH)")
    _check_devices(rc, t)
    out = Path(out or rc.values["logging"]["out_dir"] or Path("runs") / rc.path.stem)
    out = rundir.prepare(out)
    (out / "config.toml").write_text(rc.text)
    rundir.write_text_atomic(out / "config.flat", rc.flat)
    rundir.write_versions(out, classrt_version=_classrt_version(exe, t), extra={"target": target,
                                                                               "lockstep": lockstep})
    log = rundir.AppendLog(out / rundir.LOG_NAME)
    prog = Progress(rc.duration_s, rc.values["telemetry"]["progress_period_s"], enabled=not quiet)
    summary = {"config": str(rc.path), "target": target, "lockstep": lockstep, "duration_requested_s": rc.duration_s,
               "fsw": rc.fsw_kind, "fsw_cycle_s": rc.values["fsw"]["t_cycle_s"], "interrupted": False}
    old = signal.signal(signal.SIGTERM, _sigterm)
    wall0 = time.monotonic()
    proc = session = fsw_proc = None
    try:
        if t.kind == "inprocess":
            summary.update(_run_inprocess(rc, out, log, prog))
        else:
            proc, host, port = _start_classrt(t, exe, out, lockstep)
            if t.kind == "ssh":
                summary["remote"] = {"host": t.dest, "dir": proc.remote_dir, "pid": proc.remote_pid}
            _upload(host, port, rc, log)
            if rc.fsw_kind == "emulator":
                session = _observer(host, port, log)
                fsw_proc = _start_emulator(rc, out, host, port, lockstep, duration_s)
                _watch(rc, session, fsw_proc, prog, out)
            else:
                session = _controller(host, port, log)
                _drive(rc, session, lockstep, rate, prog)
    except KeyboardInterrupt:
        summary["interrupted"] = True
        print("\nclasshil run: interrupted; stopping the run and keeping the log", file=sys.stderr)
    except SessionError as e:
        summary["error"] = str(e)
        print(f"\nclasshil run: {e}", file=sys.stderr)
    finally:
        prog.done()
        try:
            if fsw_proc is not None:
                summary["fsw_exit"] = _stop_emulator(fsw_proc, interrupt=summary["interrupted"] or "error" in summary)
            if session is not None:
                if rc.fsw_kind != "emulator":
                    session.stop()
                session.close()
            if proc is not None:
                summary["classrt_exit"] = proc.stop()
                if t.kind == "ssh":
                    _fetch_remote(proc, t, out)
        finally:
            log.close()
            signal.signal(signal.SIGTERM, old)
    wall = time.monotonic() - wall0
    if (out / "fsw_result.json").exists():
        summary.update(json.loads((out / "fsw_result.json").read_text()))
    if summary.get("fsw_error") and "error" not in summary:
        summary["error"] = summary["fsw_error"]
    if summary.get("fsw_interrupted"):
        summary["interrupted"] = True
    summary.update(_results(out, wall, session))
    rundir.write_json(out / "summary.json", summary)
    _print_summary(out, summary)
    if plots and rc.values["logging"]["plots"] and summary.get("states", 0) >= 2:
        from classhil.plot.figures import plot_run
        paths = plot_run(out)
        print(f"plots: {out / 'plots'} ({len(paths)} PNG figures)")
    if rc.values["logging"]["export"]:
        from classhil.log.export import export_run
        print(f"table: {export_run(out, rc.values['logging']['export'])}")
    if "error" in summary:
        raise SessionError(summary["error"])
    return summary


# --------------------------------------------------------------------------- classrt
def _run_mode(rc, lockstep, target):
    """Hardware on a serial link (an external flight computer, an Arduino sensor emulator, the Helmholtz
    cage) runs on its own clock: only real time can pace it. Without any, lockstep is the default."""
    devices = rc.values["devices"]
    if rc.fsw_kind != "external" and not devices:
        return True if lockstep is None else bool(lockstep)
    if rc.fsw_kind == "external":
        what, where = 'fsw.kind = "external": a real flight computer', "the flight computer is"
    else:
        d = devices[0]
        what, where = f'devices[0] ("{d["name"]}", {d["role"]}): hardware in the loop', "the hardware is"
    if lockstep:
        raise ValueError(f"{what} runs on its own clock and lockstep cannot pace it; run it with --realtime")
    if target == "inprocess":
        raise ValueError(f"{what}: {where} on a serial link of classrt; the in-process loop has none "
                         "(use --target local or ssh://...)")
    return False


def _check_devices(rc, t):
    """Every [[devices]] port must exist and answer HELLO with the configured role before anything
    starts (classrt would otherwise run without it). Remote ports are checked for existence over ssh."""
    from classhil.devices import probe
    for i, d in enumerate(rc.values["devices"]):
        key = f"devices[{i}].port"
        if t.kind == "ssh":
            r = subprocess.run(tg.ssh_base(t) + [t.dest, f"test -c {shlex.quote(d['port'])} && echo ok"],
                               capture_output=True, text=True, timeout=30)
            if "ok" not in r.stdout:
                raise ValueError(f"{key}: {d['port']} is not a serial port on {t.dest}")
            continue
        if t.kind != "local":
            continue
        if not os.path.exists(d["port"]):
            raise ValueError(f"{key}: no serial port {d['port']} (`classhil devices` lists the ports present)")
        ans = probe(d["port"], d["baud"], timeout_s=2.5)
        if not ans["ok"]:
            hint = ""
            if ans["answer"].startswith("no answer"):
                hint = (f" (expected a HELLO from the {d['role']} at devices[{i}].baud = {d['baud']}: is it "
                        "connected, powered and running its classhil link?)")
            raise ValueError(f"{key}: {d['port']}: {ans['answer']}{hint}")
        if ans.get("role") != d["role"]:
            raise ValueError(f"{key}: {d['port']} answers as {ans.get('role')} '{ans.get('name')}', "
                             f"but devices[{i}].role is {d['role']}")


def _classrt_version(exe, t):
    if t.kind != "local":
        return ""
    try:
        return subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def _start_classrt(t, exe, out, lockstep):
    """classrt here or over ssh; returns the process and the TCP endpoint this machine reaches it at."""
    args = ["--port", "0"] + (["--lockstep"] if lockstep else ["--wait-start"])
    if t.kind == "local":
        proc = tg.LocalProcess([exe, *args, "--log", str(out / "classrt.chp")], out / "classrt.log")
        host, port = _wait_listening(proc.lines, proc, out)
        return proc, host, port
    rdir = tg.remote_mktemp(t)
    proc = tg.RemoteProcess(t, [exe, *args, "--log", f"{rdir}/classrt.chp"], out / "classrt.log", remote_dir=rdir)
    try:
        _, rport = _wait_listening(proc.lines, proc, out)
        return proc, "127.0.0.1", proc.open_forward(rport)
    except (SessionError, ValueError, KeyboardInterrupt):
        proc.stop()
        raise


def _upload(host, port, rc, log):
    """Upload the configuration as the controller, then give the controller role up (the emulator takes it)."""
    s = Session(SocketStream(host, port), log=log.write, name="classhil-host")
    try:
        s.hello(("controller",))
        s.upload_config(rc.flat)
    finally:
        s.close()


def _observer(host, port, log):
    s = Session(SocketStream(host, port), log=log.write, name="classhil-log")
    s.hello(("observer",))
    return s


def _controller(host, port, log):
    s = Session(SocketStream(host, port), log=log.write, name="classhil-host")
    s.hello(("controller",))
    return s


def _start_emulator(rc, out, host, port, lockstep, duration_s):
    argv = [sys.executable, "-m", "classhil.fsw", "--connect", f"{host}:{port}", "--config", str(rc.path),
            "--csv", str(out / "fsw.csv"), "--log", str(out / "fsw.chp"), "--result", str(out / "fsw_result.json")]
    if duration_s is not None:
        argv += ["--duration", repr(float(duration_s))]
    if not lockstep:
        argv.append("--realtime")
    err = open(out / "fsw.log", "wb")
    try:
        # its own session: a terminal's Ctrl-C reaches the host, which stops the emulator in order
        return subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=err, stderr=err, start_new_session=True,
                                preexec_fn=tg.die_with_parent)
    finally:
        err.close()


def _stop_emulator(p, interrupt, timeout_s=15.0):
    """At the end of a run the emulator exits by itself (it sent STOP); on Ctrl-C or an error it gets
    SIGINT and stops the run cleanly; KILL only if it does not."""
    if p.poll() is None and not interrupt:
        try:
            p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pass
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    return p.returncode


def _watch(rc, session, fsw_proc, prog, out):
    """Log what classrt publishes until the run ends (the emulator stops it, classrt then exits)."""
    csv_tail = _Tail(out / "fsw.csv")
    quiet_since = None
    while True:
        try:
            session.wait_for(["STATE"], 0.5, "telemetry")
            quiet_since = None
        except SessionError as e:
            if "closed" in str(e):
                return                          # classrt exited after the emulator's STOP
            if fsw_proc.poll() is not None and fsw_proc.returncode != 0:
                why = (out / "fsw.log").read_text(errors="replace").strip().splitlines()
                raise SessionError(f"the flight-computer emulator exited ({fsw_proc.returncode}): "
                                   f"{why[-1] if why else 'see fsw.log'}") from None
            if fsw_proc.poll() is not None:     # finished, but classrt did not close: do not wait forever
                quiet_since = quiet_since or time.monotonic()
                if time.monotonic() - quiet_since > 3.0:
                    return
            continue
        if prog.due():
            st = session.state()
            if st is not None:
                prog.show(st.time_us * 1e-6, key_figures(st, csv_tail.mode()))


class _Tail:
    """The mode in the last line of the emulator's CSV (for the progress line)."""

    def __init__(self, path):
        self.path = path

    def mode(self):
        try:
            with open(self.path, "rb") as f:
                f.seek(0, 2)
                f.seek(max(0, f.tell() - 300))
                last = f.read().decode(errors="replace").strip().splitlines()[-1]
            return last.split(",")[1] if not last.startswith("time_s") else None
        except (OSError, IndexError):
            return None


def _wait_listening(lines, proc, out, timeout_s=15.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        line = lines.get(timeout=0.1)
        if line is None:
            if proc.poll() is not None:
                raise SessionError(f"classrt exited before listening (exit {proc.poll()}; see {out / 'classrt.log'})")
            continue
        m = LISTEN_RE.search(line)
        if m:
            return m.group(1), int(m.group(2))
    raise SessionError(f"classrt did not open its TCP port within {timeout_s:g} s (see {out / 'classrt.log'})")


def _fetch_remote(proc, t, out):
    if tg.remote_fetch(t, f"{proc.remote_dir}/classrt.chp", out / "classrt.chp"):
        tg.remote_remove(t, proc.remote_dir)


# --------------------------------------------------------------------------- driving the run
def _drive(rc, session, lockstep, rate, prog):
    """No emulator (open loop, or an external flight computer on a serial link): the host is the controller."""
    from .classrt_link import ClassrtLink, RealtimeLink
    session.start(lockstep=lockstep, rate=rate)

    def on_step(link):
        if prog.due():
            st = session.state()
            if st is not None:
                prog.show(link.t, key_figures(st))
    cls = ClassrtLink if lockstep else RealtimeLink
    cls(session, SensorScale(rc.mag_lsb_t, rc.gyro_lsb_rad_s), rc.values["telemetry"]["state_period_s"],
        on_step=on_step).advance(rc.duration_s)


def _run_inprocess(rc, out, log, prog):
    """The same closed loop against classhil.core.Simulation in this process (no classrt, no sockets)."""
    from classhil.core import Simulation
    from classhil.fsw.links import state_message
    from classhil.fsw.process import FswCsv, flight_computer, result_of
    sim = Simulation.from_flat(rc.flat)
    link = SimLink(sim, SensorScale(rc.mag_lsb_t, rc.gyro_lsb_rad_s), on_frame=log.write,
                   state_period_s=rc.values["telemetry"]["state_period_s"])
    if rc.fsw_kind != "emulator":
        link.advance(rc.duration_s)
        return {}
    fc = flight_computer(rc, link)
    csv = FswCsv(out / "fsw.csv")

    def on_cycle(fc_):
        rec = fc_.records[-1]
        csv.write(rec)
        if prog.due():
            prog.show(sim.time, key_figures(state_message(sim, 0), rec.mode))
    try:
        fc.run_until(rc.duration_s, on_cycle)
    finally:
        csv.close()
    return result_of(fc)


# --------------------------------------------------------------------------- records and results
def _results(out, wall, session):
    from classhil.log.reader import read_states
    cols, events = read_states(out)
    t = cols["time_s"]
    res = {"wall_s": round(wall, 3), "states": int(len(t))}
    if len(t) == 0:
        return res
    sim_s = float(t[-1])          # simulation time starts at 0
    w = cols["rate_deg_s"]
    e = cols["pointing_error_deg"]
    res.update({
        "duration_s": sim_s, "steps": int(cols["step_count"][-1]),
        "deadline_misses": int(cols["deadline_misses"][-1]),
        "real_time_factor": round(sim_s / wall, 1) if wall > 0 else None,
        "events": len(events),
        "rate_start_deg_s": float(w[0]), "rate_end_deg_s": float(w[-1]),
        "pointing_error_start_deg": float(e[0]), "pointing_error_end_deg": float(e[-1]),
        "rate_below_0p2_deg_s_from_min": _settled(t, w, 0.2),
        "pointing_within_6_deg_from_min": _settled(t, e, 6.0),
    })
    tail = t >= t[-1] - 600.0
    res["rate_last_10min_max_deg_s"] = float(w[tail].max())
    res["pointing_error_last_10min_max_deg"] = float(e[tail].max())
    if session is not None:
        res["frames_rejected"] = session.bad_frames
    return res


def _settled(t, x, limit):
    """Minutes from which x stays below limit to the end (None if it never settles)."""
    import numpy as np
    above = np.nonzero(~(x < limit))[0]
    if len(above) == 0:
        return 0.0
    i = above[-1]
    if i == len(x) - 1:
        return None
    return round(float(t[i + 1]) / 60.0, 2)


def _print_summary(out, s):
    print(f"run: {out}")
    if "duration_s" in s:
        print(f"  simulated {s['duration_s'] / 60:.1f} min in {s['wall_s']:.1f} s wall: real-time factor "
              f"x{s['real_time_factor']:g}; {s['steps']} steps, {s['deadline_misses']} deadline misses")
        print(f"  |omega| {s['rate_start_deg_s']:.3f} -> {s['rate_end_deg_s']:.3f} deg/s (below 0.2 deg/s from "
              f"{_fmt_min(s['rate_below_0p2_deg_s_from_min'])}); antenna to nadir {s['pointing_error_start_deg']:.1f} -> "
              f"{s['pointing_error_end_deg']:.1f} deg (within 6 deg from {_fmt_min(s['pointing_within_6_deg_from_min'])})")
    if s.get("interrupted"):
        print("  interrupted: the log holds everything up to the stop")


def _fmt_min(m):
    return "never" if m is None else f"{m:.1f} min"
