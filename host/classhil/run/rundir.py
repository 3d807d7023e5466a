"""The run directory: everything a run leaves behind, written so that a crash loses nothing.

    config.toml     the configuration exactly as given
    config.flat     the canonical flat form uploaded to classrt
    versions.json   classhil version, git revision, python, platform, classrt version, command line,
                    start time (UTC)
    telemetry.chp   the raw framed telemetry log (append-only, whole frames, flushed as it goes)
    fsw.csv         the flight-computer emulator's cycle log (mode, commanded dipole, estimate)
    summary.json    duration, steps, deadline misses, key results (written at the end)
    plots/          PNG figures (`classhil plot RUN`)

Where: by default runs/<config name>/<UTC start, YYYYmmdd-HHMMSS>/, with runs/<config name>/latest
linking to the newest. An explicit --out that already holds a run is replaced only with --overwrite.
"""
import json
import os
import platform
import shutil
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import classhil
from classhil.paths import REPO_ROOT

MARKER = "versions.json"
LOG_NAME = "telemetry.chp"
LATEST = "latest"
STAMP_FORMAT = "%Y%m%d-%H%M%S"


def git_revision():
    try:
        out = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        rev = out.stdout.strip() if out.returncode == 0 else "unknown"
        dirty = subprocess.run(["git", "-C", str(REPO_ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def prepare(out_dir, overwrite=False):
    """Create the run directory given with --out (or [logging] out_dir). Nothing is ever lost: a
    directory that already holds a run (versions.json) is replaced only with overwrite=True, and then
    not if it holds other runs; any other non-empty directory is refused."""
    out = Path(out_dir)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise ValueError(f"--out {out}: exists and is not a directory")
        if any(out.iterdir()):
            if not (out / MARKER).exists():
                raise ValueError(f"--out {out}: directory exists, is not empty and is not a classhil run; "
                                 "choose another --out")
            if not overwrite:
                raise ValueError(f"--out {out}: holds a run from {run_time(out)}; choose another --out "
                                 "or add --overwrite")
            nested = [p.name for p in out.iterdir() if p.is_dir() and not p.is_symlink() and (p / MARKER).exists()]
            if nested:
                raise ValueError(f"--out {out}: holds other runs too ({', '.join(sorted(nested))}); "
                                 "--overwrite replaces one run only: choose another --out")
            for p in out.iterdir():
                shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    return out


def prepare_default(parent, now=None):
    """The default run directory: parent/<UTC YYYYmmdd-HHMMSS> (a suffix -2, -3 ... if that second is
    taken), and parent/latest, a relative symbolic link to it. A run left directly in parent by an
    earlier classhil (parent itself holds versions.json) is first moved to parent/<its start time>."""
    parent = Path(parent)
    if parent.exists() and not parent.is_dir():
        raise ValueError(f"{parent}: exists and is not a directory (the default run folder of this "
                         "configuration); give --out")
    if (parent / MARKER).exists():
        _move_legacy_run(parent)
    parent.mkdir(parents=True, exist_ok=True)
    stamp = (now or datetime.now(timezone.utc)).strftime(STAMP_FORMAT)
    for i in range(1, 1000):
        out = parent / (stamp if i == 1 else f"{stamp}-{i}")
        try:
            out.mkdir()
            break
        except FileExistsError:
            continue
    else:
        raise ValueError(f"{parent}: cannot create a new run folder for {stamp}")
    link = parent / LATEST
    if link.is_symlink() or not link.exists():
        tmp = parent / f".{LATEST}.{os.getpid()}"
        if tmp.is_symlink():
            tmp.unlink()
        os.symlink(out.name, tmp)
        os.replace(tmp, link)          # atomic: `latest` always names a run
    return out


def run_time(out):
    """When the run in `out` started (UTC), from its versions.json (the file's time for older runs)."""
    try:
        t = json.loads((Path(out) / MARKER).read_text()).get("started_utc")
    except (OSError, ValueError, AttributeError):
        t = None
    if isinstance(t, str) and t:
        return t
    try:
        m = (Path(out) / MARKER).stat().st_mtime
    except OSError:
        return "an unknown time"
    return datetime.fromtimestamp(m, timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")


def _move_legacy_run(parent):
    t = datetime.fromtimestamp((parent / MARKER).stat().st_mtime, timezone.utc)
    dest = parent / t.strftime(STAMP_FORMAT)
    while dest.exists():
        dest = Path(str(dest) + "-old")
    dest.mkdir()
    for p in list(parent.iterdir()):
        if p != dest:
            os.replace(p, dest / p.name)
    print(f"classhil run: moved the earlier run in {parent} to {dest}", file=sys.stderr)


def write_text_atomic(path, text):
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json(path, obj):
    write_text_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=_jsonable) + "\n")


def _jsonable(x):
    try:
        import numpy as np
        if isinstance(x, np.ndarray):
            return x.tolist()
        if isinstance(x, np.generic):
            return x.item()
    except ImportError:
        pass
    raise TypeError(f"not JSON serialisable: {type(x)}")


def write_versions(out, classrt_version="", extra=None):
    info = {
        "classhil": classhil.__version__,
        "git_revision": git_revision(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "classrt": classrt_version,
        "command": sys.argv,
        "started_utc": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
    }
    info.update(extra or {})
    write_json(Path(out) / MARKER, info)
    return info


class AppendLog:
    """Append-only binary log of whole frames: each write is one complete frame, flushed at once,
    so after kill -9 the file ends with the last complete frame (or a cut one the reader skips)."""

    def __init__(self, path):
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        self.bytes = 0

    def write(self, frame: bytes):
        view = memoryview(frame)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self.bytes += len(frame)

    def close(self):
        if self._fd is not None:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = None
