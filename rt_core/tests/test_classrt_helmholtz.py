"""The Helmholtz cage as a configured part of a run (rt_core/app/cage.c, cage_app.c; [helmholtz] of the host).

classrt --lockstep with a pty standing in for the cage board: the test holds the master and decodes what
classrt writes. References: classrt's own STATE of the same step (B_b, float32) rotated by the configured
cage_axes in numpy (B_cage = C B_b, float32 tolerance); the TOML calibration converted to SI (HELMHOLTZ_CAL
carries float32); the protocol's rule that a board forgets nothing it keeps in EEPROM (no calibration given:
nothing is sent). The firmware-in-the-loop test is test_classrt_fw_helmholtz.py."""
import os
import subprocess
import sys
import time

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config  # noqa: E402
from classrt_util import NATIVE, Classrt, Client, build  # noqa: E402
from test_classrt_hwsensors import Pty  # noqa: E402

from classhil import config  # noqa: E402
from classhil.protocol import (ENUMS, HELLO, HELMHOLTZ_CAL, HELMHOLTZ_SETPOINT, PROTOCOL_VERSION,  # noqa: E402
                               SPEC_DIGEST, STEP, STOP)

ROLE = ENUMS["role"]


def rot(axis, deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i] = R[j, j] = c
    R[i, j], R[j, i] = -s, s
    return R


# a general rotation: no axis of the cage along a body axis
C = rot(2, 35.0) @ rot(0, -20.0) @ rot(1, 110.0)
K_UT = [[200.0, 4.0, -2.0], [1.5, 250.0, 3.0], [-1.0, 2.5, 300.0]]      # uT/A
B_OFF_UT = [-120.0, 90.0, -150.0]


@pytest.fixture(scope="module", autouse=True)
def _build():
    build()


def doc(device, cage=None, **sections):
    d = base_config(**sections)
    d["devices"] = [{"name": "cage", "port": str(device), "role": "helmholtz"}]
    if cage is not None:
        d["helmholtz"] = cage
    return d


CAL = {"cage_axes": C.tolist(), "k_ut_per_a": K_UT, "b_offset_ut": B_OFF_UT}


def is_cal(m):
    return isinstance(m, HELMHOLTZ_CAL)


def check_cal(m):
    assert list(m.K) == pytest.approx([x * 1e-6 for r in K_UT for x in r], rel=1e-6)
    assert list(m.B_offset) == pytest.approx([x * 1e-6 for x in B_OFF_UT], rel=1e-6)


def board_hello(pty):
    pty.write(HELLO(protocol_version=PROTOCOL_VERSION, role=ROLE.helmholtz, node_name="helmholtz",
                    spec_digest=SPEC_DIGEST))


def test_setpoint_is_the_body_field_in_cage_axes_and_the_calibration_is_uploaded(tmp_path):
    pty = Pty()
    link = tmp_path / "cage"                 # a symlink, so the "port" can come back as another pty
    link.symlink_to(pty.path)
    rt = Classrt(tmp_path, ["--lockstep", "--port", "0"], config.to_flat(doc(link, CAL)))
    try:
        check_cal(pty.take(is_cal, 1)[0])    # at open
        c = Client(rt.port)
        c.recv("HELLO")
        worst, n = 0.0, 0
        for k in range(1, 41):               # 0.2 s of 5 ms steps: one setpoint per step (rt.truth_every 1)
            t = 5_000 * k
            c.send(STEP(t_us=t))
            c.recv("STEP_REPLY")
            b_b = np.array(c.recv("STATE").B_b, dtype=float)
            sp = pty.take(lambda m, t=t: isinstance(m, HELMHOLTZ_SETPOINT) and m.time_us == t, 1)[0]
            want = C @ b_b
            err = np.abs(np.array(sp.B) - want).max()
            # float32 on the wire twice (B_b in STATE, B in the setpoint): a few ulp of |B|
            assert err <= 1e-6 * np.linalg.norm(b_b), (t, list(sp.B), want)
            assert np.abs(np.array(sp.B) - b_b).max() > 1e-2 * np.linalg.norm(b_b), "not rotated"
            worst, n = max(worst, err / np.linalg.norm(b_b)), n + 1
        print(f"\nHELMHOLTZ_SETPOINT = C B_b: {n} steps, worst |error| / |B| = {worst:.2e}")
        assert not [m for m in pty.got if is_cal(m)], "the calibration goes out at configuration, not per step"
        # the board reset (HELLO after its bootloader): the calibration again, no HELLO back
        pty.got.clear()
        board_hello(pty)
        check_cal(pty.take(is_cal, 1)[0])
        pty.pump(0.3)
        assert not [m for m in pty.got if isinstance(m, HELLO)]
        # hang-up: the port comes back (another pty behind the same path): again
        pty = pty.replace_behind(link)
        check_cal(pty.take(is_cal, 1, timeout=8)[0])
        c.send(STOP(reason=0))
        assert rt.wait(10) == 0
    finally:
        rt.kill()
        pty.close()
    err = rt.stderr()
    lines = [ln.split("(HELMHOLTZ_CAL) ", 1)[1] for ln in err.splitlines() if "link cage: cage calibration sent" in ln]
    assert lines == ["at open", "after its HELLO", "after the port was reopened"], err


def test_config_upload_sends_the_calibration_to_an_open_link(tmp_path):
    """classrt started on --serial with no configuration: nothing goes out until a CONFIG upload brings one."""
    from classhil.protocol import CONFIG_CHUNK
    pty = Pty()
    rt = Classrt(tmp_path, ["--lockstep", "--port", "0", "--serial", f"cage:helmholtz:{pty.path}"])
    try:
        pty.pump(0.3)
        assert not [m for m in pty.got if is_cal(m)]
        text = config.to_flat(doc(pty.path, CAL))   # the link is classrt's own (--serial): not in the upload
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith("links.cage.")) + "\n"
        c = Client(rt.port)
        c.recv("HELLO")
        data = text.encode()
        for off in range(0, len(data), 200):
            chunk = data[off:off + 200]
            c.send(CONFIG_CHUNK(offset=off, total_length=len(data), length=len(chunk), data=list(chunk.ljust(200, b"\0"))))
            ack = c.recv("CONFIG_ACK")
        assert ack.status == ENUMS["config_status"].complete, ack
        check_cal(pty.take(is_cal, 1)[0])
        c.send(STOP(reason=0))
        assert rt.wait(10) == 0
    finally:
        rt.kill()
        pty.close()
    assert "link cage: cage calibration sent (HELMHOLTZ_CAL) after a CONFIG upload" in rt.stderr(), rt.stderr()


def test_no_calibration_configured_nothing_is_sent(tmp_path):
    """Without k/b_offset the board keeps its EEPROM calibration: no HELMHOLTZ_CAL at open or after HELLO, and
    the setpoints still go out (identity cage axes: B_cage = B_b)."""
    pty = Pty()
    rt = Classrt(tmp_path, ["--lockstep", "--port", "0"], config.to_flat(doc(pty.path)))
    try:
        c = Client(rt.port)
        c.recv("HELLO")
        board_hello(pty)
        c.send(STEP(t_us=5_000))
        c.recv("STEP_REPLY")
        b_b = np.array(c.recv("STATE").B_b, dtype=float)
        sp = pty.take(lambda m: isinstance(m, HELMHOLTZ_SETPOINT), 1)[0]
        assert list(sp.B) == pytest.approx(list(b_b), rel=1e-6)
        pty.pump(0.3)
        assert not [m for m in pty.got if is_cal(m)]
        c.send(STOP(reason=0))
        assert rt.wait(10) == 0
    finally:
        rt.kill()
        pty.close()
    assert "HELMHOLTZ_CAL" not in rt.stderr()


def _refused(tmp_path, text):
    p = tmp_path / "bad.cfg"
    p.write_text(text)
    r = subprocess.run([str(NATIVE), "--config", str(p), "--lockstep", "--port", "0"], capture_output=True,
                       text=True, timeout=10)
    assert r.returncode == 2 and "listening" not in r.stdout, (r.returncode, r.stdout, r.stderr)
    return r.stderr


def _flat_with(tmp_path, replace, **sections):
    text = config.to_flat(doc(tmp_path / "nodev", CAL, **sections))
    for k, v in replace.items():
        lines = [ln for ln in text.splitlines() if not ln.startswith(k + " ")]
        text = "\n".join(lines + ([f"{k} = {v}"] if v is not None else [])) + "\n"
    return text


@pytest.mark.parametrize("replace,want", [
    ({"helmholtz.cage_from_body": "[1, 0, 0, 0, 1, 0, 0, 0, 1.01]"}, "helmholtz.cage_from_body: not a rotation"),
    ({"helmholtz.cage_from_body": "[0, 1, 0, 1, 0, 0, 0, 0, 1]"}, "helmholtz.cage_from_body: not a rotation"),  # det -1
    ({"helmholtz.cage_from_body": "[1, 0, 0, 0, 1, 0]"}, "helmholtz.cage_from_body: expected 9 numbers"),
    ({"helmholtz.k_t_per_a": "[2e-4, 0, 0, 4e-4, 0, 0, 0, 0, 3e-4]"}, "helmholtz.k_t_per_a: singular"),
    ({"helmholtz.k_t_per_a": "[1e-4, 2e-4, 0, 2e-4, 4e-4, 0, 0, 0, 3e-4]"}, "helmholtz.k_t_per_a: singular"),
    ({"helmholtz.b_offset_t": None}, "helmholtz.k_t_per_a: needs helmholtz.b_offset_t"),
    ({"helmholtz.gain": "1"}, "helmholtz.gain: unknown key"),
    ({"sim.dt_s": "0.05"}, "sim.dt_s: HELMHOLTZ_SETPOINT every sim.dt_s x rt.truth_every = 0.05 s x 1 = 50 ms"),
    ({"rt.truth_every": "9"}, "rt.truth_every: HELMHOLTZ_SETPOINT every sim.dt_s x rt.truth_every = 0.005 s x 9"),
])
def test_bad_cage_configuration_is_refused_naming_the_key(tmp_path, replace, want):
    err = _refused(tmp_path, _flat_with(tmp_path, replace))
    assert want in err, err
    if "truth_every" in want or "sim.dt_s" in want:
        assert "at most 40 ms" in err and "after 50 ms without a setpoint" in err, err


def test_the_watchdog_rule_allows_exactly_40_ms(tmp_path):
    """8 x 5 ms = 40 ms is accepted (classrt starts), 9 x 5 ms is not (above)."""
    pty = Pty()
    try:
        text = config.to_flat(doc(pty.path, CAL, rt={"truth_every": 8}))
        rt = Classrt(tmp_path, ["--lockstep", "--port", "0"], text)
        rt.kill()
    finally:
        pty.close()


def test_watchdog_rule_needs_a_helmholtz_link(tmp_path):
    """Without a helmholtz link the setpoint rate is nobody's business: sim.dt_s = 0.05 runs."""
    text = config.to_flat(base_config(sim={"dt_s": 0.05}))
    rt = Classrt(tmp_path, ["--lockstep", "--port", "0"], text)
    rt.kill()


def test_real_time_mode_rotates_the_setpoint_and_uploads_the_calibration(tmp_path):
    """Real time (0.6 s): the same engine path on the real-time thread; setpoints matched to the STATE of the
    same step (an observer on TCP) by their time stamps."""
    pty = Pty()
    rt = Classrt(tmp_path, ["--port", "0", "--duration", "0.6", "--policy", "other"], config.to_flat(doc(pty.path, CAL)))
    try:
        obs = Client(rt.port, role=ROLE.observer)
        states = {}
        end = time.monotonic() + 10
        while rt.proc.poll() is None and time.monotonic() < end:
            pty.pump(0.01)
            for m in obs.drain(0.01):
                if type(m).__name__ == "STATE":
                    states[m.time_us] = np.array(m.B_b, dtype=float)
        assert rt.wait(10) == 0
        pty.pump(0.1)
    finally:
        rt.kill()
        pty.close()
    cal = [m for m in pty.got if is_cal(m)]
    assert len(cal) == 1 and pty.got.index(cal[0]) == 0, "the calibration first, at open"
    check_cal(cal[0])
    sps = [m for m in pty.got if isinstance(m, HELMHOLTZ_SETPOINT)]
    matched = [(sp, states[sp.time_us]) for sp in sps if sp.time_us in states]
    assert len(sps) >= 60 and len(matched) >= 30, (len(sps), len(matched))
    for sp, b_b in matched:
        assert np.abs(np.array(sp.B) - C @ b_b).max() <= 1e-6 * np.linalg.norm(b_b), (sp.time_us, list(sp.B))


def _near_singular(eps):
    return (np.array([[1.0, 0.0, 0.0], [1.0, eps, 0.0], [0.0, 0.0, 1.0]]) * 2e-4).tolist()


def _tilted(d):
    C = np.eye(3)
    C[2, 2] = 1.0 + d
    return C.tolist()


# (host [helmholtz] / [rt] / [sim] values, the key both must name or None): each boundary from both sides
AGREE = [
    (dict(cage={"cage_axes": _tilted(0.4e-4)}), None),
    (dict(cage={"cage_axes": _tilted(0.6e-4)}), "cage"),
    (dict(cage={"k_t_per_a": _near_singular(1e-5), "b_offset_ut": [0, 0, 0]}), None),
    (dict(cage={"k_t_per_a": _near_singular(5e-7), "b_offset_ut": [0, 0, 0]}), "k"),
    (dict(rt={"truth_every": 8}), None),
    (dict(rt={"truth_every": 9}), "rt.truth_every"),
    (dict(sim={"dt_s": 0.04}), None),
    (dict(sim={"dt_s": 0.041}), "sim.dt_s"),
]
HOST_KEY = {"cage": "helmholtz.cage_axes", "k": "helmholtz.k_t_per_a"}
RT_KEY = {"cage": "helmholtz.cage_from_body", "k": "helmholtz.k_t_per_a"}


@pytest.mark.parametrize("case,key", AGREE)
def test_host_and_classrt_agree_on_every_boundary(tmp_path, case, key):
    cage = {"cage_axes": "identity", **case.get("cage", {})}
    d = doc("/dev/null", cage, **{k: v for k, v in case.items() if k != "cage"})
    try:
        config.to_flat(d)
        host = None
    except config.ConfigError as e:
        host = e.key
    assert host == HOST_KEY.get(key, key)
    # classrt gets the same values, written straight into the flat form (the host would not write them)
    base = config.to_flat(doc(tmp_path / "nodev", {"cage_axes": "identity"}))
    lines = [ln for ln in base.splitlines() if not ln.startswith(("helmholtz.", "sim.dt_s", "rt.truth_every"))]
    c = case.get("cage", {})
    lines.append(f"helmholtz.cage_from_body = {np.ravel(c.get('cage_axes', np.eye(3))).tolist()}")
    if "k_t_per_a" in c:
        lines += [f"helmholtz.k_t_per_a = {np.ravel(c['k_t_per_a']).tolist()}", "helmholtz.b_offset_t = [0, 0, 0]"]
    lines.append(f"sim.dt_s = {case.get('sim', {}).get('dt_s', 0.005)!r}")
    lines.append(f"rt.truth_every = {case.get('rt', {}).get('truth_every', 1)}")
    text = "\n".join(lines) + "\n"
    if key is None:
        pty = Pty()
        try:
            Classrt(tmp_path, ["--lockstep", "--port", "0"], text.replace(str(tmp_path / "nodev"), pty.path)).kill()
        finally:
            pty.close()
    else:
        err = _refused(tmp_path, text)
        assert f"{RT_KEY.get(key, key)}: " in err, err
