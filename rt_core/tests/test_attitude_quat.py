"""Quaternion helpers (paper eq. 1-5, scalar first, q_ib body -> inertial) against scipy's Rotation:
R(q) of eq. 2-5, DCM -> quaternion round trip (Shepperd, every branch), the Hamilton product composing
rotations, rotation of vectors without a DCM, Euler sequences, and eq. 6-7 kinematics against a finite
difference of R(q(t))."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from classhil._cffi import load

ffi, lib = load("_core")


def dcm(q):
    R = ffi.new("double[3][3]")
    lib.chl_quat_to_dcm(list(q), R)
    return np.array([[R[i][j] for j in range(3)] for i in range(3)])


def rng_quats(n, seed=0):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def test_dcm_is_paper_eq_2_5_and_scipy_active_rotation():
    for q in rng_quats(50):
        R = dcm(q)
        R_ref = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()   # scipy: scalar last
        assert np.allclose(R, R_ref, atol=1e-15)
        q1, q2, q3, q4 = q
        assert R[0, 0] == pytest.approx(q1**2 + q2**2 - q3**2 - q4**2, abs=1e-15)   # eq. 2, first entry
        assert R[1, 0] == pytest.approx(2 * (q2 * q3 + q1 * q4), abs=1e-15)          # v_I = R v_b
    assert np.allclose(dcm([2.0, 0, 0, 0]), np.eye(3))                              # non-unit q: R(q/|q|)


def test_dcm_to_quat_round_trip_all_branches():
    qs = list(rng_quats(200, 1)) + [np.array(v) for v in ([1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1])]
    for q in qs:
        out = ffi.new("double[4]")
        lib.chl_dcm_to_quat(ffi.new("double[3][3]", dcm(q).tolist()), out)
        out = np.array(list(out))
        assert out[0] >= 0
        assert min(np.max(np.abs(out - q)), np.max(np.abs(out + q))) < 1e-14


def test_product_composes_and_rotate_matches_dcm():
    p, q = rng_quats(2, 2)
    r = ffi.new("double[4]")
    lib.chl_quat_mul(list(p), list(q), r)
    assert np.allclose(dcm(list(r)), dcm(p) @ dcm(q), atol=1e-15)
    v = np.array([0.3, -1.2, 2.0])
    a, b = ffi.new("double[3]"), ffi.new("double[3]")
    lib.chl_quat_rotate(list(p), list(v), a)
    lib.chl_quat_rotate_inv(list(p), list(v), b)
    assert np.allclose(list(a), dcm(p) @ v, atol=1e-14)
    assert np.allclose(list(b), dcm(p).T @ v, atol=1e-14)
    assert lib.chl_quat_angle(list(p), list(-p)) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("seq", ["321", "123", "313", "212"])
def test_euler_sequences_match_scipy_intrinsic(seq):
    ang = np.array([0.3, -0.7, 1.1])
    q = ffi.new("double[4]")
    assert lib.chl_quat_from_euler(seq.encode(), list(ang), q) == 0
    axes = "".join("XYZ"[int(c) - 1] for c in seq)               # upper case: intrinsic in scipy
    assert np.allclose(dcm(list(q)), Rotation.from_euler(axes, ang).as_matrix(), atol=1e-15)
    assert lib.chl_quat_from_euler(b"311", list(ang), q) == lib.CHL_E_ARG


def test_kinematics_eq_6_7_against_finite_difference():
    q = rng_quats(1, 3)[0]
    w = np.array([0.02, -0.05, 0.03])
    qd = ffi.new("double[4]")
    lib.chl_quat_derivative(list(q), list(w), qd)
    h = 1e-6
    qp, qm = q + h * np.array(list(qd)), q - h * np.array(list(qd))
    Rdot = (dcm(qp) - dcm(qm)) / (2 * h)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    assert np.allclose(Rdot, dcm(q) @ W, atol=1e-9)               # R_dot = R [omega_b x]
