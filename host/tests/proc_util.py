"""Test helper: the processes a test started, found by a unique marker in their command line."""
import os
from pathlib import Path


def processes_with(marker):
    """PIDs whose command line mentions marker (a unique temporary path)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if marker in (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace"):
                    out.append(int(d.name))
            except OSError:
                pass
    return [p for p in out if p != os.getpid()]
