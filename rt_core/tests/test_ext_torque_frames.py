"""External torques in every frame (body, ECI, LVLH, ECEF), in the run configuration and on the wire.

- ECEF: a torque fixed in ITRS axes, held 10 min, changes the ECI angular momentum by the sum over the steps
  of R_ie(t_k) T_e dt (the integrator holds each step's torque: zero-order hold), with R_ie(t_k) built
  independently by astropy (ITRS -> GCRS of the three unit vectors at every step time, offline, with the
  same UT1-UTC and polar motion given to the simulation). Tolerance 1e-6 of |dH|. The environment is
  updated only every 50 steps (5 s) here: the ECEF torque must not use that stale Earth rotation
  (5 s x 7.29e-5 rad/s = 3.6e-4 rad, 360 times the tolerance), which the test shows it would miss.
- LVLH: the same sum with the paper's LVLH triad built here in numpy from the simulated r, v.
- The EXT_TORQUE message in frames lvlh and ecef over classrt's lockstep wire gives exactly (bit for bit)
  the state of the same torque scheduled in the configuration.
- Bad frames: a configuration error naming external_torques[i].frame / ext.frame; EXT_TORQUE with
  frame 9 gets NACK(bad_argument) and changes nothing.
"""
import os
import sys

import numpy as np
import pytest
from astropy.utils import iers

iers.conf.auto_download = False  # never reach the network
import astropy.units as u  # noqa: E402
from astropy.coordinates import GCRS, ITRS, CartesianRepresentation  # noqa: E402
from astropy.coordinates.builtin_frames.utils import get_polar_motion  # noqa: E402
from astropy.time import Time  # noqa: E402

from classhil import config  # noqa: E402
from classhil.config import ConfigError  # noqa: E402
from classhil.core import Simulation  # noqa: E402
from classhil.core.sim import SimulationError  # noqa: E402
from classhil.protocol import ENUMS, EXT_TORQUE, STEP, STOP  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import base_config, quat_to_dcm  # noqa: E402
from classrt_util import Classrt, Client, build  # noqa: E402

TORQUE_FRAME = ENUMS["torque_frame"]
NACK_REASON = ENUMS["nack_reason"]
START = "2020-02-14T06:00:00"          # near the TLE epoch of _sim_common.ISS_L1, inside astropy's IERS-B table
DT = 0.1
T0, DUR = 10.0, 600.0                   # torque window: steps with T0 <= t_k < T0 + DUR
T_E = np.array([4e-8, -7e-8, 5e-8])     # N m: small, so the body turns slowly and RK4 holds H to ~1e-12
REL_TOL = 1e-6
ARCSEC = np.pi / 180 / 3600


def _eop():
    t = Time(START, scale="utc")
    xp, yp = get_polar_motion(t)
    return {"dut1_s": float(t.delta_ut1_utc), "xp_arcsec": float(xp) / ARCSEC, "yp_arcsec": float(yp) / ARCSEC}


def _doc(frame=None, torque=T_E, env_every=50, t0=T0, dur=DUR):
    d = base_config(sim={"dt_s": DT, "duration_s": 3600.0, "env_every": env_every, "start_utc": START + "Z"},
                    eop=_eop(), spacecraft={"inertia_kg_m2": [0.02, 0.03, 0.04]},
                    attitude={"q": [0.836, -0.029, -0.52, -0.173], "omega_rad_s": [0.001, -0.002, 0.0015]})
    d["orbit"]["sgp4_dt_s"] = 0.0
    if frame is not None:
        d["external_torques"] = [{"t_start_s": t0, "duration_s": dur, "frame": frame,
                                  "torque_nm": [float(x) for x in torque]}]
    return d


def _step_times():
    n = int(round(DUR / DT))
    return T0 + DT * np.arange(n)


def _run_window(sim, record=None):
    """Steps to T0 - 5 s, then past the window; returns dH (ECI). record(sim) is called at each step start."""
    sim.run_until(T0 - 5.0)
    H0 = sim.h_inertial
    n = int(round((DUR + 10.0) / DT))
    if record is None:
        sim.step(n)
    else:
        for _ in range(n):
            record(sim)
            sim.step(1)
    return sim.h_inertial - H0


def _astropy_R_ie(times_s):
    """ITRS -> GCRS rotation at each time (n, 3, 3), columns = the ITRS unit vectors in GCRS."""
    t = Time(START, scale="utc") + times_s * u.s
    cols = []
    for e in np.eye(3):
        rep = CartesianRepresentation(np.tile(e[:, None], (1, len(times_s))) * u.km)
        g = ITRS(rep, obstime=t).transform_to(GCRS(obstime=t))
        cols.append(g.cartesian.xyz.to_value(u.km).T)
    return np.stack(cols, axis=2)


@pytest.mark.filterwarnings("ignore")  # astropy: ERFA "dubious year" for UTC near leap-second table ends
def test_ecef_torque_matches_astropy_rotation():
    sim = Simulation.from_dict(_doc("ecef"))
    dH = _run_window(sim)
    R = _astropy_R_ie(_step_times())
    ref = (R @ T_E).sum(axis=0) * DT                    # zero-order hold: one R_ie(t_k) T_e dt per step
    err = np.linalg.norm(dH - ref) / np.linalg.norm(ref)
    frozen = R[0] @ T_E * DUR                           # the torque direction of the window's start only
    # the environment's R_ei, refreshed every 50 steps (t = 10 s is a refresh: step 100)
    stale = sum(R[(k // 50) * 50] @ T_E for k in range(len(R))) * DT
    err_frozen = np.linalg.norm(frozen - ref) / np.linalg.norm(ref)
    err_stale = np.linalg.norm(stale - ref) / np.linalg.norm(ref)
    print(f"ECEF torque, 600 s: |dH - astropy sum| / |dH| = {err:.2e} (tolerance {REL_TOL:g}); a frozen "
          f"direction would be {err_frozen:.2e} off, the 5 s stale Earth rotation {err_stale:.2e}")
    assert err < REL_TOL
    assert err_frozen > 100 * REL_TOL and err_stale > 100 * REL_TOL   # the test can tell them apart


def _lvlh_R_il(r, v):
    z = -r / np.linalg.norm(r)
    h = np.cross(r, v)
    y = -h / np.linalg.norm(h)
    x = np.cross(y, z)
    return np.column_stack([x, y, z])


def test_lvlh_torque_matches_numpy_lvlh_triad():
    T_l = np.array([-3e-8, 6e-8, 2e-8])
    sim = Simulation.from_dict(_doc("lvlh", T_l))
    ref = np.zeros(3)

    def record(s):
        if T0 - 1e-9 <= s.time < T0 + DUR - 1e-9:
            nonlocal ref
            ref = ref + _lvlh_R_il(s.r_eci, s.v_eci) @ T_l * DT

    dH = _run_window(sim, record)
    err = np.linalg.norm(dH - ref) / np.linalg.norm(ref)
    print(f"LVLH torque, 600 s: |dH - numpy LVLH sum| / |dH| = {err:.2e} (tolerance {REL_TOL:g})")
    assert err < REL_TOL
    # over 600 s the LVLH triad turns by 0.65 rad: far from a fixed ECI torque
    assert np.linalg.norm(_lvlh_R_il(sim.r_eci, sim.v_eci) @ T_l * DUR - ref) > 0.1 * np.linalg.norm(ref)


def test_body_and_eci_frames_unchanged():
    """Body: dH_body = T_b dt summed in body axes is R(q) T_b per step in ECI; ECI: exactly T_i * duration."""
    T = np.array([2e-8, 5e-8, -4e-8])
    dH = _run_window(Simulation.from_dict(_doc("eci", T)))
    assert np.allclose(dH, T * DUR, rtol=0, atol=1e-9 * np.linalg.norm(T * DUR))
    sim = Simulation.from_dict(_doc("body", T))
    ref = np.zeros(3)

    def record(s):
        nonlocal ref
        if T0 - 1e-9 <= s.time < T0 + DUR - 1e-9:
            ref = ref + quat_to_dcm(s.q_ib) @ T * DT

    dH = _run_window(sim, record)
    # a body torque turns with the body within the step: 1st-order hold error ~ |omega| dt / 2 ~ 1e-4
    assert np.linalg.norm(dH - ref) < 2e-4 * np.linalg.norm(ref)


def test_c_setter_accepts_every_frame_and_refuses_others():
    from classhil._cffi import load
    ffi, lib = load("_core")
    sim = Simulation.from_dict(_doc())
    T = ffi.new("double[3]", [1e-8, 0, 0])
    for f in (lib.CHL_FRAME_BODY, lib.CHL_FRAME_ECI, lib.CHL_FRAME_LVLH, lib.CHL_FRAME_ECEF):
        assert lib.chl_sim_set_external_torque(sim._sim, f, T) == 0
    assert lib.CHL_FRAME_ECEF == 3 == TORQUE_FRAME.ecef and lib.CHL_FRAME_LVLH == 2 == TORQUE_FRAME.lvlh
    for f in (-1, 4, 9):
        assert lib.chl_sim_set_external_torque(sim._sim, f, T) != 0


# ---------------------------------------------------------------- configuration errors

def test_bad_frame_in_toml_names_the_key():
    d = _doc("ned")
    with pytest.raises(ConfigError) as e:
        config.to_flat(d)
    msg = str(e.value)
    assert "external_torques[0].frame" in msg and "'ecef'" in msg and "'lvlh'" in msg
    d = _doc("ecef")
    d["external_torques"].append({"t_start_s": 1.0, "duration_s": 1.0, "frame": "ECEF", "torque_nm": [0, 0, 1]})
    with pytest.raises(ConfigError, match=r"external_torques\[1\]\.frame"):
        config.to_flat(d)


def test_bad_frame_in_flat_text_names_the_key():
    flat = config.to_flat(_doc("ecef"))
    assert "ext.frame = [3]" in flat.replace("3.0", "3")
    for bad in ("9", "4", "-1"):
        text = flat.replace("ext.frame = [3.0]", f"ext.frame = [{bad}]").replace("ext.frame = [3]",
                                                                                 f"ext.frame = [{bad}]")
        with pytest.raises(SimulationError) as e:
            Simulation.from_flat(text)
        msg = str(e.value)
        assert "ext.frame" in msg and "3 (ECEF)" in msg and "2 (LVLH)" in msg, msg


# ---------------------------------------------------------------- over classrt's wire (lockstep)

@pytest.fixture(scope="module")
def classrt_exe():
    return build()


T_WIRE0_US, T_WIRE_DUR_US, T_WIRE_END_US = 1_000_000, 2_000_000, 4_000_000


def _wire_doc(frame=None, torque=None):
    d = _doc(frame, torque, env_every=20, t0=T_WIRE0_US / 1e6, dur=T_WIRE_DUR_US / 1e6)
    d["sim"]["dt_s"] = 0.005
    return d


def _classrt_state(tmp, name, doc, cmd=None):
    """classrt --lockstep on doc; cmd (an EXT_TORQUE) is sent stamped T_WIRE0_US; returns the last STATE and
    everything else received."""
    d = tmp / name
    d.mkdir()
    rt = Classrt(d, ["--lockstep"], config.to_flat(doc) + "tcp.port = 0\n")
    c = Client(rt.port)
    c.recv("HELLO")
    if cmd is not None:
        c.send(cmd, time_us=T_WIRE0_US)
    c.send(STEP(t_us=T_WIRE_END_US))
    r = c.recv("STEP_REPLY")
    assert r.t_us == T_WIRE_END_US
    s = c.recv("STATE")
    rest = c.drain(0.2)
    c.send(STOP(reason=0))
    assert rt.wait(10) == 0
    return s, rest


@pytest.mark.parametrize("frame", ["lvlh", "ecef"])
def test_wire_ext_torque_equals_scheduled_torque(tmp_path, classrt_exe, frame):
    T = [3e-5, -2e-5, 4e-5]      # f32-exact values are not needed: both sides get the f32 of the message
    T32 = [float(np.float32(x)) for x in T]
    cmd = EXT_TORQUE(torque=T, frame=getattr(TORQUE_FRAME, frame), duration_us=T_WIRE_DUR_US)
    s_wire, _ = _classrt_state(tmp_path, "wire", _wire_doc(), cmd)
    s_cfg, _ = _classrt_state(tmp_path, "cfg", _wire_doc(frame, T32))
    s_none, _ = _classrt_state(tmp_path, "none", _wire_doc())
    assert list(s_wire.q_ib) == list(s_cfg.q_ib) and list(s_wire.omega_b) == list(s_cfg.omega_b)
    dw = np.linalg.norm(np.subtract(s_wire.omega_b, s_none.omega_b))
    print(f"EXT_TORQUE {frame} over the wire = scheduled {frame} torque bit for bit; |d omega| = {dw:.3e} rad/s")
    assert dw > 1e-3       # it did act (|T| 5.4e-5 N m over 2 s on J ~ 0.03 kg m^2)


def test_wire_ext_torque_bad_frame_nacked_and_not_applied(tmp_path, classrt_exe):
    cmd = EXT_TORQUE(torque=[1e-3, 1e-3, 1e-3], frame=9, duration_us=T_WIRE_DUR_US)
    s_bad, rest = _classrt_state(tmp_path, "bad", _wire_doc(), cmd)
    nacks = [m for m in rest if type(m).__name__ == "NACK"]
    assert len(nacks) == 1
    assert nacks[0].reason == NACK_REASON.bad_argument and nacks[0].refused_id == 31 and nacks[0].code == 9
    s_none, _ = _classrt_state(tmp_path, "none", _wire_doc())
    assert list(s_bad.q_ib) == list(s_none.q_ib) and list(s_bad.omega_b) == list(s_none.omega_b)


def test_wire_known_frames_accepted_unknown_refused(tmp_path, classrt_exe):
    rt = Classrt(tmp_path, ["--lockstep"], config.to_flat(_wire_doc()) + "tcp.port = 0\n")
    c = Client(rt.port)
    c.recv("HELLO")
    for bad in (4, 9, 255):
        c.send(EXT_TORQUE(torque=[1e-3, 0, 0], frame=bad, duration_us=0), time_us=0)
        n = c.recv("NACK")
        assert n.reason == NACK_REASON.bad_argument and n.refused_id == 31 and n.code == bad
    for f in ("body", "eci", "lvlh", "ecef"):
        c.send(EXT_TORQUE(torque=[1e-3, 0, 0], frame=getattr(TORQUE_FRAME, f), duration_us=0), time_us=0)
    c.send(STEP(t_us=10_000))
    c.recv("STEP_REPLY")
    assert not [m for m in c.drain(0.2) if type(m).__name__ == "NACK"]     # a known frame is accepted
    c.send(STOP(reason=0))
    assert rt.wait(10) == 0
