"""The flight-computer emulator as its own process: `python -m classhil.fsw --connect HOST:PORT --config RUN.toml`.

It connects to classrt as a flight computer does in lockstep (HELLO as controller, then as fc), starts the run,
advances simulation time event by event with STEP (or, with --realtime, follows classrt's clock), reads the
software sensors' SENSOR frames, sends ACTUATOR frames, and stops the run at the end. Its own frames go to
--log (append-only), its cycle records to --csv, and a short result to --result (JSON).
Exit status: 0 done, 130 interrupted (SIGINT/SIGTERM: the run is stopped cleanly), 1 link or run error,
2 bad configuration.
"""
import argparse
import json
import math
import signal
import sys


class FswCsv:
    """The emulator's cycle log, one line per control cycle, flushed as it goes (kept after a crash)."""
    HEADER = "time_s,mode,m_cmd_x,m_cmd_y,m_cmd_z,rate_est_deg_s,ekf_ready,q_est_0,q_est_1,q_est_2,q_est_3\n"

    def __init__(self, path):
        self.f = open(path, "w", buffering=1)
        self.f.write(self.HEADER)

    def write(self, rec):
        q = rec.q_ib_est if rec.q_ib_est is not None else [float("nan")] * 4
        self.f.write(f"{rec.t_s:.3f},{rec.mode},{rec.m_cmd[0]:.6g},{rec.m_cmd[1]:.6g},{rec.m_cmd[2]:.6g},"
                     f"{math.degrees(rec.rate_est):.6g},{int(rec.ekf_ready)},{q[0]:.9f},{q[1]:.9f},{q[2]:.9f},{q[3]:.9f}\n")

    def close(self):
        self.f.close()


def flight_computer(rc, link):
    """The emulator of a checked run configuration, with its own on-board orbit and field model."""
    from .emulator import FlightComputer
    from .onboard import OnboardModel
    ob = OnboardModel(*rc.tle, rc.start_jd, igrf_model=rc.fsw.igrf_model, opsmode=rc.values["orbit"]["opsmode"])
    return FlightComputer(link, rc.fsw, reference=ob)


def result_of(fc, interrupted=False, error=None):
    recs = fc.records if fc is not None else []
    first = lambda cond: next((round(r.t_s / 60, 2) for r in recs if cond(r)), None)  # noqa: E731
    return {"fsw_cycles": len(recs), "fsw_mode_end": recs[-1].mode if recs else None,
            "fsw_pointing_from_min": first(lambda r: r.mode == "pointing"),
            "fsw_ekf_ready_from_min": first(lambda r: r.ekf_ready), "fsw_interrupted": interrupted,
            "fsw_error": error}


def _connect(Session, SocketStream, SessionError, host, port, log, tries=60):
    """HELLO as controller + fc. The host has just uploaded the configuration as the controller and
    closed that connection; until classrt has seen it close, a new controller is refused: retry."""
    import time
    for i in range(tries):
        s = Session(SocketStream(host, port), log=log.write if log else None, name="classhil-fsw")
        try:
            s.hello(("controller", "fc"))
            return s
        except SessionError as e:
            s.close()
            if "second_controller" not in str(e) or i == tries - 1:
                raise
            time.sleep(0.05)


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m classhil.fsw", description=__doc__.split("\n")[0])
    ap.add_argument("--connect", required=True, help="classrt's TCP endpoint, HOST:PORT")
    ap.add_argument("--config", required=True, help="the run configuration (TOML)")
    ap.add_argument("--duration", type=float, help="override the run length (s)")
    ap.add_argument("--realtime", action="store_true", help="follow classrt's real-time clock instead of STEP")
    ap.add_argument("--csv", help="cycle records (CSV)")
    ap.add_argument("--log", help="append-only log of every frame this flight computer sent and received")
    ap.add_argument("--result", help="JSON summary of the emulator's run")
    a = ap.parse_args(argv)
    from classhil.config import ConfigError
    from classhil.run.classrt_link import ClassrtLink, RealtimeLink
    from classhil.run.configure import load_run_config
    from classhil.run.rundir import AppendLog
    from classhil.run.session import Session, SessionError, SocketStream
    from .links import SensorScale
    try:
        rc = load_run_config(a.config, a.duration)
        if rc.fsw is None:
            raise ConfigError("fsw.kind", "this configuration has no flight-computer emulator (kind = \"emulator\")")
        host, _, port = a.connect.rpartition(":")
        port = int(port)
    except (ConfigError, ValueError) as e:
        print(f"classhil.fsw: error: {e}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, _sigterm)
    log = AppendLog(a.log) if a.log else None
    csv = FswCsv(a.csv) if a.csv else None
    fc, status, interrupted, error = None, 0, False, None
    session = None
    try:
        session = _connect(Session, SocketStream, SessionError, host, port, log)
        session.start(lockstep=not a.realtime)
        scale = SensorScale(rc.mag_lsb_t, rc.gyro_lsb_rad_s)
        period = rc.values["telemetry"]["state_period_s"]
        link = (RealtimeLink if a.realtime else ClassrtLink)(session, scale, period)
        fc = flight_computer(rc, link)
        fc.run_until(rc.duration_s, (lambda f: csv.write(f.records[-1])) if csv else None)
    except KeyboardInterrupt:
        status, interrupted = 130, True
    except (SessionError, OSError) as e:
        status, error = 1, str(e)
        print(f"classhil.fsw: {e}", file=sys.stderr)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)     # a second Ctrl-C must not cut the clean-up short
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if session is not None:
            session.stop()
            session.close()
        if a.result:
            with open(a.result, "w") as f:
                json.dump(result_of(fc, interrupted, error), f, indent=2)
        if csv:
            csv.close()
        if log:
            log.close()
    return status
