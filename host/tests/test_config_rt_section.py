"""The [rt] section of the run configuration (classhil.config.rt_sections): classrt's own deployment keys.

- Every key reaches the flat text as classrt's rt.<key>, and classrt (started with --lockstep --config)
  accepts the result; keys the user leaves out are not emitted (classrt's defaults stay the one source).
- A bad policy, an out-of-range value, a wrong-length coil list: ConfigError naming rt.<key>.
- Host and classrt agree on every range: the ranges are read from rt_core/app/options.c (store_key's NUM
  lines, the coil scale's checks) and the policy names from rt_core/rt/crt_sched.c; each boundary value is
  accepted by both, and one step past each boundary is refused by both, each naming the key.
- rt.coil_am2_per_a reaches classrt's physics: ACTUATOR coil_mode = current is refused without it and gives
  m = I x k per coil with it.
- configure.py's emulator default for rt.actuator_timeout_s yields to a value given in [rt].
"""
import copy
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from classhil import config
from classhil.config import ConfigError
from classhil.config import rt_sections
from classhil.paths import EXAMPLES_DIR, REPO_ROOT
from classhil.protocol import ACTUATOR, ENUMS, STEP, STOP

sys.path.insert(0, str(REPO_ROOT / "rt_core" / "tests"))
from _sim_common import base_config  # noqa: E402
from classrt_util import Client, build  # noqa: E402

OPTIONS_C = (REPO_ROOT / "rt_core" / "app" / "options.c").read_text()
SCHED_C = (REPO_ROOT / "rt_core" / "rt" / "crt_sched.c").read_text()
INT_KEYS = [k for k, (lo, hi) in rt_sections.RANGES.items() if isinstance(lo, int)]
SIX_COILS = [{"axis": a, "max_dipole_am2": 0.2} for a in ("+x", "+y", "+z", "-x", "-y", "-z")]


@pytest.fixture(scope="module")
def exe():
    return build()


def _doc(rt=None, coils=SIX_COILS):
    d = base_config(sim={"dt_s": 0.01}, coils=copy.deepcopy(coils))
    if rt is not None:
        d["rt"] = rt
    return d


def _rt_lines(flat):
    return {ln.split(" = ")[0]: ln.split(" = ", 1)[1] for ln in flat.splitlines() if ln.startswith("rt.")}


def _classrt(exe, tmp, flat, name="run.cfg"):
    """Starts classrt --lockstep on flat. Returns (None, proc) when it listens, else (its error text, None)."""
    p = Path(tmp) / name
    p.write_text(flat + "tcp.port = 0\n")
    proc = subprocess.Popen([str(exe), "--lockstep", "--quiet", "--config", str(p)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if "listening on" in line:
        return None, proc, int(re.search(r":(\d+)", line.split("listening on")[1]).group(1))
    _, err = proc.communicate(timeout=10)
    assert proc.returncode != 0
    return err.strip(), None, None


def _accepts(exe, tmp, flat, name="run.cfg"):
    err, proc, _ = _classrt(exe, tmp, flat, name)
    if proc is not None:
        proc.kill()
        proc.wait(10)
    return err


# ---------------------------------------------------------------- ranges read from classrt's source

def _options_c_ranges():
    """{key: (lo, hi)} of every NUM("rt.<key>", lo, hi, ...) in options.c."""
    out = {}
    for k, lo, hi in re.findall(r'NUM\("rt\.([a-z_]+)",\s*([-0-9.e]+),\s*([-0-9.e]+),', OPTIONS_C):
        out[k] = (float(lo), float(hi))
    return out


def test_host_ranges_are_classrt_ranges():
    c = _options_c_ranges()
    assert set(c) == set(rt_sections.RANGES), "a key of options.c is missing from [rt], or the reverse"
    for k, (lo, hi) in rt_sections.RANGES.items():
        assert (float(lo), float(hi)) == c[k], k
        f = rt_sections.RT.field(k)
        assert f.allowed == (lo, hi) and f.default is None and f.doc
    pol = re.search(r"tab\[\] = \{(.*?)\};", SCHED_C, re.S).group(1)
    assert re.findall(r'\{"([a-z]+)", CRT_POL_', pol) == rt_sections.POLICIES
    # the coil scale: "k >= 0 && k <= 1e6" and "v->n > 6"
    m = re.search(r"rt\.coil_am2_per_a.*?v->n > (\d+).*?k >= ([-0-9.e]+) && k <= ([-0-9.e]+)", OPTIONS_C, re.S)
    assert int(m.group(1)) == rt_sections.COIL_K_MAX_N
    assert (float(m.group(2)), float(m.group(3))) == rt_sections.COIL_K_RANGE
    # every rt key classrt documents in its header is a field of [rt], with the unit in the name
    doc_keys = set(re.findall(r"rt\.([a-z0-9_]+)", (REPO_ROOT / "rt_core/app/options.h").read_text()))
    assert doc_keys == {f.name for f in rt_sections.RT.fields}


# ---------------------------------------------------------------- every key reaches classrt

EVERY = {"policy": "fifo", "priority": 42, "runtime_us": 800, "deadline_us": 4000, "telemetry_every": 3,
         "truth_every": 7, "max_catchup": 50, "actuator_timeout_s": 2.5, "link_timeout_s": 1.5, "cpu": -1,
         "coil_am2_per_a": [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]}


def test_every_key_reaches_the_flat_text_and_classrt_accepts_it(exe, tmp_path):
    flat = config.to_flat(_doc(EVERY))
    got = _rt_lines(flat)
    assert set(got) == {f"rt.{k}" for k in EVERY}
    assert got["rt.policy"] == '"fifo"' and got["rt.priority"] == "42" and got["rt.actuator_timeout_s"] == "2.5"
    assert got["rt.coil_am2_per_a"] == "[0.5, 0.6, 0.7, 0.8, 0.9, 1.0]"
    assert _accepts(exe, tmp_path, flat) is None
    # one number for every coil; and with no [rt] (or an empty one) nothing is emitted
    assert _rt_lines(config.to_flat(_doc({"coil_am2_per_a": 0.25}, coils=[])))["rt.coil_am2_per_a"] == "0.25"
    assert _rt_lines(config.to_flat(_doc())) == {} and _rt_lines(config.to_flat(_doc({}))) == {}


def test_coil_scale_reaches_classrt(exe, tmp_path):
    """ACTUATOR coil_mode = current: refused without rt.coil_am2_per_a, m_cmd = I k with it."""
    amps = [0.1, 0.2, 0.3, 0.0, 0.0, 0.0]
    res = {}
    for name, rt in (("without", None), ("with", {"coil_am2_per_a": [0.5, 0.25, 0.125, 1.0, 1.0, 1.0]})):
        err, proc, port = _classrt(exe, tmp_path, config.to_flat(_doc(rt)), f"{name}.cfg")
        assert err is None, err
        c = Client(port)
        c.recv("HELLO")
        c.send(ACTUATOR(coil_mask=0b111111, coil_mode=ENUMS["coil_mode"].current, coil=amps, wheel_mask=0,
                        wheel_mode=0, wheel=[0.0] * 4), time_us=0)
        c.send(STEP(t_us=20_000))
        c.recv("STEP_REPLY")
        res[name] = (c.recv("STATE"), c.drain(0.2))
        c.send(STOP(reason=0))
        assert proc.wait(10) == 0
    s, rest = res["without"]
    assert list(s.m_cmd) == [0.0, 0.0, 0.0]
    assert any(type(m).__name__ == "EVENT" and "rt.coil_am2_per_a" in m.detail for m in rest)
    s, _ = res["with"]
    assert s.m_cmd == pytest.approx([0.05, 0.05, 0.0375], rel=1e-6)   # +x, +y, +z coils: I k each


# ---------------------------------------------------------------- errors name rt.<key>

def _host_error(rt, coils=SIX_COILS):
    with pytest.raises(ConfigError) as e:
        config.to_flat(_doc(rt, coils))
    return e.value


@pytest.mark.parametrize("rt,key", [
    ({"policy": "rr"}, "rt.policy"), ({"policy": "FIFO"}, "rt.policy"), ({"policy": 1}, "rt.policy"),
    ({"priority": 0}, "rt.priority"), ({"priority": 80.5}, "rt.priority"), ({"priority": "80"}, "rt.priority"),
    ({"runtime_us": 9}, "rt.runtime_us"), ({"deadline_us": -1}, "rt.deadline_us"),
    ({"telemetry_every": 0}, "rt.telemetry_every"), ({"truth_every": 1_000_001}, "rt.truth_every"),
    ({"max_catchup": 0}, "rt.max_catchup"), ({"actuator_timeout_s": -0.1}, "rt.actuator_timeout_s"),
    ({"link_timeout_s": 3601}, "rt.link_timeout_s"), ({"cpu": -3}, "rt.cpu"), ({"cpu": "auto"}, "rt.cpu"),
    ({"coil_am2_per_a": [0.5, 0.5, 0.5]}, "rt.coil_am2_per_a"), ({"coil_am2_per_a": []}, "rt.coil_am2_per_a"),
    ({"coil_am2_per_a": -1}, "rt.coil_am2_per_a"), ({"coil_am2_per_a": "0.5"}, "rt.coil_am2_per_a"),
    ({"coil_am2_per_a": [0.5] * 5 + [2e6]}, "rt.coil_am2_per_a"), ({"coil_am2_per_a": True}, "rt.coil_am2_per_a"),
    ({"runtime": 100}, "rt.runtime"),
])
def test_bad_values_name_the_key(rt, key):
    e = _host_error(rt)
    assert e.key == key and str(e).startswith(key + ": ")


def test_coil_list_checked_against_coils():
    e = _host_error({"coil_am2_per_a": [0.5] * 6}, coils=SIX_COILS[:4])
    assert e.key == "rt.coil_am2_per_a" and "6 values for 4 [[coils]]" in str(e)
    e = _host_error({"coil_am2_per_a": [0.5] * 7}, coils=SIX_COILS + SIX_COILS[:1])
    assert e.key == "rt.coil_am2_per_a" and "at most 6" in str(e)
    assert "rt.coil_am2_per_a = [0.5, 0.5, 0.5, 0.5]" in config.to_flat(_doc({"coil_am2_per_a": [0.5] * 4},
                                                                               coils=SIX_COILS[:4]))


# ---------------------------------------------------------------- both sides agree on every boundary

def _past(k, v, up):
    """One step past a boundary: 1 for integer keys, 1e-6 s for the timeouts."""
    step = 1 if k in INT_KEYS else 1e-6
    return v + step if up else v - step


def test_boundaries_accepted_by_both_one_past_refused_by_both(exe, tmp_path):
    base = config.to_flat(_doc())
    for side, i in (("lo", 0), ("hi", 1)):
        rt = {k: r[i] for k, r in rt_sections.RANGES.items()}
        rt["coil_am2_per_a"] = [rt_sections.COIL_K_RANGE[i]] * 6
        flat = config.to_flat(_doc(rt))                       # the host accepts every boundary at once
        assert len(_rt_lines(flat)) == len(rt)
        assert _accepts(exe, tmp_path, flat, f"{side}.cfg") is None, side
    for pol in rt_sections.POLICIES:
        assert _accepts(exe, tmp_path, config.to_flat(_doc({"policy": pol})), f"{pol}.cfg") is None
    refused = [(k, _past(k, r[i], i == 1)) for k, r in rt_sections.RANGES.items() for i in (0, 1)]
    refused += [("policy", "rr"), ("coil_am2_per_a", [rt_sections.COIL_K_RANGE[1] * (1 + 1e-9)] * 6),
                ("coil_am2_per_a", [-1e-9] * 6), ("coil_am2_per_a", [0.5] * 7)]
    for n, (k, v) in enumerate(refused):
        e = _host_error({k: v}, coils=SIX_COILS + ([SIX_COILS[0]] if k == "coil_am2_per_a" and len(v) == 7 else []))
        assert e.key == f"rt.{k}", (k, v, e)
        line = f"rt.{k} = " + (f'"{v}"' if isinstance(v, str) else repr(v))   # what classrt would get
        err = _accepts(exe, tmp_path, base + line + "\n", f"past{n}.cfg")
        assert err is not None and f"rt.{k}:" in err, (k, v, err)


# ---------------------------------------------------------------- the emulator's actuator timeout

def test_emulator_timeout_yields_to_rt_section(tmp_path):
    from classhil.run.configure import load_run_config
    text = (EXAMPLES_DIR / "capsat_detumble.toml").read_text()
    p = tmp_path / "a.toml"
    p.write_text(text)
    flat = load_run_config(p).flat
    assert [ln for ln in flat.splitlines() if ln.startswith("rt.actuator_timeout_s")] == \
        ["rt.actuator_timeout_s = 8.0"]                        # fsw.t_cycle_s + 1
    p.write_text(text + "\n[rt]\nactuator_timeout_s = 12.5\npolicy = \"fifo\"\n")
    flat = load_run_config(p).flat
    assert [ln for ln in flat.splitlines() if ln.startswith("rt.actuator_timeout_s")] == \
        ["rt.actuator_timeout_s = 12.5"]
    assert 'rt.policy = "fifo"' in flat.splitlines()
