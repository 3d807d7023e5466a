"""Where the repository's pieces are, for code that runs from a source checkout."""
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_ROOT = PACKAGE_DIR.parent.parent
RT_CORE_DIR = REPO_ROOT / "rt_core"
PROTOCOL_DIR = REPO_ROOT / "protocol"
FIRMWARE_DIR = REPO_ROOT / "firmware"
EXAMPLES_DIR = REPO_ROOT / "examples"
