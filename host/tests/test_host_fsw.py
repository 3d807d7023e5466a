"""Flight-computer emulator logic: the CAPSat cycle timing, the control laws, the estimator.

References: scipy's Rotation for the quaternion arithmetic; the paper's timing (Figures 9, 10);
energy arguments for the signs of the laws.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from classhil.fsw import laws, quat
from classhil.fsw.emulator import FlightComputer, FswParams
from classhil.fsw.estimator import AttitudeEKF, wahba
from classhil.fsw.schedule import COIL_ORDER, CycleTiming, coil_dipoles, cycle_events

rng = np.random.default_rng(7)


def sp(q):  # scalar-first -> scipy (scalar-last)
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])


def test_quat_against_scipy():
    for _ in range(50):
        q = quat.normalize(rng.normal(size=4))
        p = quat.normalize(rng.normal(size=4))
        assert np.allclose(quat.to_dcm(q), sp(q).as_matrix(), atol=1e-12)
        assert np.allclose(quat.to_dcm(quat.multiply(p, q)), (sp(p) * sp(q)).as_matrix(), atol=1e-12)
        q2 = quat.from_dcm(quat.to_dcm(q))
        assert min(np.abs(q2 - q).max(), np.abs(q2 + q).max()) < 1e-12
        w = rng.normal(size=3) * 0.2
        got = quat.to_dcm(quat.propagate(q, w, 3.0))
        assert np.allclose(got, (sp(q) * Rotation.from_rotvec(w * 3.0)).as_matrix(), atol=1e-12)
    with pytest.raises(ValueError):
        quat.normalize([0, 0, 0, 0])


class RecordingLink:
    """Records every coil command with its time; sensors return fixed values."""

    def __init__(self, b=(2e-5, -1e-5, 3e-5), w=(0.1, 0.05, -0.1)):
        self.t, self.b, self.w = 0.0, np.array(b), np.array(w)
        self.cmds, self.reads = [], []

    def advance(self, t):
        assert t >= self.t - 1e-12, "time went backwards"
        self.t = t

    def read_mag(self, i):
        self.reads.append(("mag", i, self.t))
        return self.b + self.t * np.array([1e-6, 2e-6, -1e-6])

    def read_gyro(self, i):
        self.reads.append(("gyro", i, self.t))
        return self.w

    def set_coil(self, k, m, on):
        self.cmds.append((self.t, k, m, on))

    def dipole_at(self, t):
        state = {}
        for tc, k, m, on in self.cmds:
            if tc <= t + 1e-12:
                state[k] = m if on else 0.0
        d = np.zeros(3)
        for k, m in state.items():
            d["XYZ".index(COIL_ORDER[k][1])] += m
        return d


def test_cycle_timing_is_the_papers():
    tm = CycleTiming()
    assert tm.t_sense_s == pytest.approx(2.4)
    ev = cycle_events(tm)
    reads = [(e.kind, e.t_s) for e in ev if e.kind in ("mag", "gyro")]
    assert reads == [("mag", 0.4), ("mag", 0.8), ("mag", 1.2), ("mag", 1.6),
                     ("gyro", 1.8), ("gyro", 2.0), ("gyro", 2.2), ("gyro", 2.4)]
    on = [e.t_s for e in ev if e.kind == "coil_on"]
    off = [e.t_s for e in ev if e.kind == "coil_off"]
    assert on == pytest.approx([2.4, 2.6, 2.8, 3.0, 3.2, 3.4])
    assert off == pytest.approx([3.9, 4.1, 4.3, 4.5, 4.7, 4.9])
    assert ev[-1].t_s == 7.0
    with pytest.raises(ValueError, match="t_cycle_s"):
        CycleTiming(t_cycle_s=4.0).check()
    with pytest.raises(ValueError, match="t_mag_s"):
        CycleTiming(t_mag_s=-0.4).check()


def test_staircase_over_one_cycle():
    """Figure 10: zero for 2.4 s, six steps up 0.2 s apart, 0.5 s hold, six steps down."""
    link = RecordingLink()
    fc = FlightComputer(link, FswParams(mode="bdot", k_bdot=1e4, m_coil_max=1.0))
    fc.run_cycle()
    fc.run_cycle()              # a second cycle: the staircase repeats 7 s later
    m = fc.records[1].m_cmd
    assert np.all(np.abs(m) > 0)
    t0 = 7.0
    ts = np.round(np.arange(0, 7.0, 0.05), 3)
    mags = np.array([np.linalg.norm(link.dipole_at(t0 + t)) for t in ts])
    assert np.all(mags[ts < 2.4 - 1e-9] == 0)
    # after coil k (k = 0..5) is on, the dipole is the sum of the first k+1 half-axis contributions
    for k in range(6):
        t_step = 2.4 + 0.2 * k
        expect = np.zeros(3)
        for j in range(k + 1):
            expect["XYZ".index(COIL_ORDER[j][1])] += 0.5 * m["XYZ".index(COIL_ORDER[j][1])]
        assert np.allclose(link.dipole_at(t0 + t_step + 0.1), expect)
        assert np.allclose(link.dipole_at(t0 + t_step - 0.1), expect - 0.5 * m * np.eye(3)["XYZ".index(COIL_ORDER[k][1])])
    assert np.allclose(link.dipole_at(t0 + 3.4), m) and np.allclose(link.dipole_at(t0 + 3.89), m)
    for k in range(6):
        t_off = 3.9 + 0.2 * k
        assert not np.allclose(link.dipole_at(t0 + t_off - 0.01), link.dipole_at(t0 + t_off + 0.01))
    assert np.all(mags[ts >= 4.9] == 0)
    # sensors were read one after another, only while every coil was off
    for kind, _, t in link.reads:
        assert np.allclose(link.dipole_at(t - 1e-9), 0), (kind, t)


def test_bdot_dissipates_energy_and_matches_minus_omega_cross_b():
    for _ in range(20):
        q = quat.normalize(rng.normal(size=4))
        w = rng.normal(size=3) * 0.1
        b_i = rng.normal(size=3) * 3e-5
        ts = np.array([0.4, 0.8, 1.2, 1.6])
        bb = [quat.to_dcm(quat.propagate(q, w, t)).T @ b_i for t in ts]
        dbdt = laws.bdot_slope(ts, bb)
        b_mid = quat.to_dcm(quat.propagate(q, w, 1.0)).T @ b_i
        assert np.allclose(dbdt, -np.cross(w, b_mid), rtol=0.02, atol=1e-9)
        m = laws.bdot(dbdt, 1e4)
        assert w @ np.cross(m, b_mid) <= 0          # torque opposes the rate: energy decreases


def test_coil_allocation_with_reversed_coils():
    """A coil mounted the other way round (axis -x) gets the opposite command; the total is kept."""
    axes = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, 1]]
    coils, m = coil_dipoles([0.1, -0.06, 0.02], 1.0, axes)
    assert np.allclose(coils, [0.05, -0.03, 0.01, -0.05, 0.03, 0.01])
    assert np.allclose(np.array(axes).T @ np.array(coils), [0.1, -0.06, 0.02]) and np.allclose(m, [0.1, -0.06, 0.02])


def test_resolution_and_saturation():
    assert np.allclose(laws.above_resolution([1e-7, -3e-7, 2e-7], 2e-7), [0, -3e-7, 2e-7])
    coils, m = coil_dipoles([0.5, -0.1, 0.05], 0.1)      # x needs 0.5 > 2 * 0.1: scale by 0.4
    assert np.allclose(m, [0.2, -0.04, 0.02])
    assert np.allclose(coils, [0.1, -0.02, 0.01, 0.1, -0.02, 0.01])


def test_pd_pointing_law_and_lvlh_error():
    r = np.array([6778e3, 0, 0.0])
    v = np.array([0, 7668.0 * np.cos(0.9), 7668.0 * np.sin(0.9)])
    R_il = quat.lvlh_dcm(r, v)
    assert np.allclose(R_il[:, 2], -r / np.linalg.norm(r))
    assert np.allclose(R_il[:, 1], -np.cross(r, v) / np.linalg.norm(np.cross(r, v)))
    assert np.allclose(R_il.T @ R_il, np.eye(3), atol=1e-12)
    # body aligned with LVLH and turning with it: no error, no torque
    q_il = quat.from_dcm(R_il)
    w_orb = R_il.T @ np.cross(r, v) / (r @ r)
    q_lb, w_br = laws.lvlh_error(q_il, w_orb, r, v)
    assert abs(abs(q_lb[0]) - 1) < 1e-12 and np.allclose(w_br, 0, atol=1e-15)
    # small rotation about body x away from LVLH: the torque turns it back (negative x)
    q_ib = quat.multiply(q_il, [np.cos(0.05), np.sin(0.05), 0, 0])
    q_lb, w_br = laws.lvlh_error(q_ib, quat.to_dcm(q_ib).T @ np.cross(r, v) / (r @ r), r, v)
    assert np.allclose(sp(q_lb).as_rotvec(), [0.1, 0, 0], atol=1e-12)
    u = laws.pd_pointing(q_lb, w_br, 1e-6, 1e-3)
    assert u[0] < 0 and abs(u[1]) < 1e-15 and abs(u[2]) < 1e-15
    # the dipole gives the part of u perpendicular to B
    b = np.array([1e-5, 2e-5, -3e-5])
    u = np.array([1e-7, -2e-7, 5e-8])
    m = laws.torque_to_dipole(u, b)
    u_perp = u - (u @ b) / (b @ b) * b
    assert np.allclose(np.cross(m, b), u_perp, rtol=1e-12)


def test_mode_switch_hysteresis():
    s = laws.ModeSwitch("auto", rate_on=0.01, rate_off=0.02, n_cycles=3)
    modes = [s.update(r) for r in [0.05, 0.005, 0.005, 0.015, 0.005, 0.005, 0.005, 0.015, 0.03]]
    assert modes == ["bdot"] * 6 + ["pointing", "pointing", "bdot"]
    with pytest.raises(ValueError, match="fsw.mode"):
        laws.ModeSwitch("spin")


def test_wahba_recovers_rotation():
    R = Rotation.random(random_state=3).as_matrix()
    body = rng.normal(size=(6, 3))
    assert np.allclose(wahba(body, body @ R.T), R, atol=1e-12)


def test_ekf_converges_from_magnetometer_and_gyro():
    """Slowly rotating body, inertial field direction turning as along an orbit, noisy sensors."""
    q = quat.normalize([0.427, 0.468, 0.137, 0.762])
    w = np.radians([0.05, -0.07, 0.03])
    bias = np.radians([0.02, -0.01, 0.015])
    ekf = AttitudeEKF(sigma_mag=0.01, init_window_s=600.0)
    n_orb = 2 * np.pi / 5570.0

    def b_ref(t):
        a = 2 * n_orb * t
        return 3e-5 * np.array([np.cos(a), np.sin(a) * 0.8, 0.6 * np.sin(a)])

    errs = []
    for cyc in range(600):
        t0 = 7.0 * cyc
        for k in range(4):
            t = t0 + 0.4 * (k + 1)
            qt = quat.propagate(q, w, t)
            bm = quat.to_dcm(qt).T @ b_ref(t) + rng.normal(size=3) * 2e-7
            ekf.magnetometer(t, bm, b_ref(t))
        ekf.gyro(t0 + 2.1, w + bias + rng.normal(size=3) * 1e-5)
        if ekf.ready:
            qt = quat.propagate(q, w, ekf.t)
            errs.append(np.degrees((sp(qt).inv() * sp(ekf.q)).magnitude()))
    assert ekf.ready
    assert max(errs[-100:]) < 1.0, max(errs[-100:])
    assert np.allclose(ekf.bias, bias, atol=np.radians(0.005))


def test_a_run_ending_inside_a_cycle_runs_that_cycles_events_up_to_the_end():
    """--duration 3: the first coil steps (2.4, 2.6, 2.8, 3.0 s) happen although the 7 s cycle is not over;
    nothing after the end is run, and a later run_until resumes the cycle where it stopped."""
    link = RecordingLink()
    fc = FlightComputer(link, FswParams(mode="bdot", k_bdot=1e4, m_coil_max=1.0))
    seen = []
    fc.run_until(3.0, on_cycle=lambda f: seen.append(len(f.records)))
    assert link.t == 3.0 and len(fc.records) == 1 and seen == [1]
    assert [(t, k, on) for t, k, _, on in link.cmds] == [(pytest.approx(2.4 + 0.2 * k), k, True) for k in range(4)]
    assert [r[0] for r in link.reads] == ["mag"] * 4 + ["gyro"] * 4
    # resumed: the same commands at the same times as one uninterrupted run to 14 s
    fc.run_until(14.0, on_cycle=lambda f: seen.append(len(f.records)))
    ref = RecordingLink()
    fc_ref = FlightComputer(ref, FswParams(mode="bdot", k_bdot=1e4, m_coil_max=1.0))
    fc_ref.run_until(14.0)
    assert [(round(t, 9), k, on) for t, k, _, on in link.cmds] == [(round(t, 9), k, on) for t, k, _, on in ref.cmds]
    assert len(fc.records) == len(fc_ref.records) == 2 and seen == [1, 2]
    assert link.t == 14.0


def test_lockstep_log_starts_at_t0_and_a_short_run_switches_the_coils(tmp_path):
    """Against classrt in lockstep (the emulator's own process): the log holds the STATE of t = 0 (the first
    STEP is to t = 0) and, with --duration 3, the coils come on at 2.4 s as in the paper's Figure 10."""
    from classhil.log.reader import read_states
    from classhil.paths import EXAMPLES_DIR
    from classhil.run.runner import run
    s = run(EXAMPLES_DIR / "capsat_detumble.toml", out=tmp_path / "r", lockstep=True, duration_s=3.0, quiet=True,
            plots=False)
    cols, _ = read_states(tmp_path / "r")
    t = cols["time_s"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(3.0) and s["steps"] == 60
    # the initial state is the configuration's: |omega| = 9.6 deg/s (paper eq. 27), q_ib of eq. 29
    assert cols["rate_deg_s"][0] == pytest.approx(np.linalg.norm([5.9, 4.2, -6.3]), rel=1e-6)
    q0 = np.array([cols[f"q_ib_{i}"][0] for i in range(4)])
    assert np.allclose(q0, quat.normalize([0.24, 0.189, 0.917, -0.258]), atol=1e-6)
    m = np.abs(np.stack([cols[f"m_cmd_{a}"] for a in "xyz"])).sum(axis=0)
    assert np.all(m[t < 2.4 + 1e-9] == 0) and np.all(m[t > 2.5] > 0)
