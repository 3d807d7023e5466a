"""The live progress line of `classhil run`: a bar, simulated time, real-time factor, key figures."""
import math
import sys
import time


class Progress:
    def __init__(self, total_s, period_s=0.5, stream=None, enabled=True):
        # sys.stderr is looked up now, not at import: it may have been replaced since (tests, daemons)
        stream = sys.stderr if stream is None else stream
        self.total, self.period, self.stream = total_s, period_s, stream
        self.enabled = enabled and total_s > 0
        self.t_wall0 = time.monotonic()
        self._last = 0.0
        self._shown = False
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self._next_pct = 10.0

    def due(self):
        return self.enabled and time.monotonic() - self._last >= self.period

    def _plain(self, t_s, line):
        """Not a terminal (a pipe, a CI log): one line per tenth of the run instead of a redrawn bar."""
        pct = 100.0 * t_s / self.total
        if pct + 1e-9 >= self._next_pct:
            self._next_pct = (int(pct // 10) + 1) * 10.0
            self.stream.write(line.lstrip("\r").rstrip() + "\n")
            self.stream.flush()

    def show(self, t_s, figures):
        self._last = time.monotonic()
        frac = min(1.0, t_s / self.total)
        n = int(frac * 30)
        wall = max(self._last - self.t_wall0, 1e-9)
        figs = "  ".join(f"{k} {v}" for k, v in figures.items())
        k, unit = time_unit(self.total)
        line = f"\r[{'#' * n}{'.' * (30 - n)}] {frac * 100:5.1f}%  t {t_s / k:7.1f}/{self.total / k:.1f} {unit}  " \
               f"x{t_s / wall:6.0f} real time  {figs}"
        if not self.tty:
            self._plain(t_s, line)
            return
        self.stream.write(line[:160].ljust(120))
        self.stream.flush()
        self._shown = True

    def finish(self, t_s, figures):
        """The run completed: a last line at its end time (the periodic lines may have stopped short of
        100 %), whatever the refresh period."""
        if not self.enabled:
            return
        if not self.tty and self._next_pct <= 100.0:
            self._next_pct = 0.0           # not printed yet: print it now
        self.show(t_s, figures)

    def done(self):
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()


def time_unit(total_s):
    """Seconds for runs under 10 min, minutes under 10 h, hours above: a 15 s run is not '0.2 min'."""
    if total_s < 600.0:
        return 1.0, "s"
    if total_s < 36000.0:
        return 60.0, "min"
    return 3600.0, "h"


def key_figures(state, mode=None):
    """|omega| (deg/s) and the antenna-to-nadir angle (deg) of a STATE message."""
    w = math.degrees(math.sqrt(sum(x * x for x in state.omega_b)))
    q0, q1, q2, q3 = state.q_ib
    zb = (2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3)
    r = state.r_eci
    rn = math.sqrt(sum(x * x for x in r)) or 1.0
    c = -sum(a * b for a, b in zip(zb, r)) / rn / (math.sqrt(sum(x * x for x in zb)) or 1.0)
    out = {"|w|": f"{w:.3f} deg/s", "antenna-nadir": f"{math.degrees(math.acos(max(-1.0, min(1.0, c)))):5.1f} deg"}
    if mode:
        out["mode"] = mode
    return out
