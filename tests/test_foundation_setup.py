"""The setup script: one list of Debian packages, apt-get as root, the exact command otherwise.

The script is copied beside a package list of our own, so the test never installs anything and
never reaches the network: a package that cannot exist is "missing", and an unprivileged run must
fail with the exact command to type instead of half-installing.
"""
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "install-system-deps.sh"


def _setup_copy(packages):
    # pytest's tmp_path is private to root; the unprivileged run needs a folder it can read.
    top = Path(tempfile.mkdtemp(prefix="classhil-setup-", dir="/tmp"))
    d = top / "scripts"
    d.mkdir()
    shutil.copy(SCRIPT, d / SCRIPT.name)
    (d / "system-packages.txt").write_text("# test list\n\n" + "\n".join(packages) + "\n")
    for p in (top, d, d / SCRIPT.name, d / "system-packages.txt"):
        os.chmod(p, 0o755)
    return d / SCRIPT.name


def test_every_listed_package_is_installed_here():
    # What CI installs is what the list says; after setup the script has nothing left to do.
    out = subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "installing" not in out.stdout


def test_unprivileged_run_prints_the_exact_command():
    script = _setup_copy(["bash", "classhil-no-such-package-xyz"])
    out = subprocess.run(["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups",
                          "bash", str(script)], capture_output=True, text=True, timeout=60)
    shutil.rmtree(script.parent.parent)
    assert out.returncode == 1, out.stderr
    assert "missing Debian packages: classhil-no-such-package-xyz" in out.stderr
    assert "apt-get install -y classhil-no-such-package-xyz" in out.stderr
    assert " bash" not in out.stderr.split("missing Debian packages:")[1].splitlines()[0]


def test_listed_names_are_plain_package_names():
    names = [l.strip() for l in (ROOT / "scripts" / "system-packages.txt").read_text().splitlines()
             if l.strip() and not l.lstrip().startswith("#")]
    assert len(names) == len(set(names)) >= 10
    for n in names:
        assert " " not in n and n.replace(":arm64", "").replace("-", "").replace(".", "").isalnum(), n
