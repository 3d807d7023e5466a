"""The run directory: everything a run leaves behind, written so that a crash loses nothing.

    config.toml     the configuration exactly as given
    config.flat     the canonical flat form uploaded to classrt
    versions.json   classhil version, git revision, python, platform, classrt version, command line
    telemetry.chp   the raw framed telemetry log (append-only, whole frames, flushed as it goes)
    fsw.csv         the flight-computer emulator's cycle log (mode, commanded dipole, estimate)
    summary.json    duration, steps, deadline misses, key results (written at the end)
    plots/          PNG figures (`classhil plot RUN`)
"""
import json
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

import classhil
from classhil.paths import REPO_ROOT

MARKER = "versions.json"
LOG_NAME = "telemetry.chp"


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


def prepare(out_dir):
    """Create (or reuse) the run directory. An existing directory is reused only if it is a classhil
    run directory (it holds versions.json) or empty, so a wrong --out never wipes someone's files."""
    out = Path(out_dir)
    if out.exists():
        if not out.is_dir():
            raise ValueError(f"--out {out}: exists and is not a directory")
        if any(out.iterdir()) and not (out / MARKER).exists():
            raise ValueError(f"--out {out}: directory exists and is not a classhil run; choose another")
        for p in out.iterdir():
            shutil.rmtree(p) if p.is_dir() else p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    return out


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
