"""Shared helpers of the simulation tests (test_attitude_*, test_torques_*, test_sim_*, test_config_*)."""
import numpy as np

ISS_L1 = "1 25544U 98067A   20045.18587073  .00000950  00000-0  25302-4 0  9990"
ISS_L2 = "2 25544  51.6443 242.7420 0004615 225.0295 296.6842 15.49163961209246"
NO_TORQUES = {"gravity_gradient": False, "aero": False, "srp": False, "residual_dipole": False}


def base_config(**sections):
    d = {"orbit": {"tle_line1": ISS_L1, "tle_line2": ISS_L2}, "torques": dict(NO_TORQUES)}
    for k, v in sections.items():
        d.setdefault(k, {})
        if isinstance(v, dict) and isinstance(d[k], dict):
            d[k].update(v)
        else:
            d[k] = v
    return d


def random_inertia(rng):
    """A random physical inertia: principal moments obeying the triangle inequality, random axes."""
    while True:
        p = rng.uniform(0.005, 0.05, 3)
        if p[0] < p[1] + p[2] and p[1] < p[0] + p[2] and p[2] < p[0] + p[1]:
            break
    a = rng.normal(size=(3, 3))
    Q, _ = np.linalg.qr(a)
    return Q @ np.diag(p) @ Q.T


def quat_to_dcm(q):
    q1, q2, q3, q4 = q / np.linalg.norm(q)
    return np.array([
        [q1 * q1 + q2 * q2 - q3 * q3 - q4 * q4, 2 * (q2 * q3 - q1 * q4), 2 * (q2 * q4 + q1 * q3)],
        [2 * (q2 * q3 + q1 * q4), q1 * q1 - q2 * q2 + q3 * q3 - q4 * q4, 2 * (q3 * q4 - q1 * q2)],
        [2 * (q2 * q4 - q1 * q3), 2 * (q3 * q4 + q1 * q2), q1 * q1 - q2 * q2 - q3 * q3 + q4 * q4]])


def quat_angle(p, q):
    """Rotation angle between two attitudes (rad)."""
    d = abs(float(np.dot(p, q)) / (np.linalg.norm(p) * np.linalg.norm(q)))
    # 2 acos(d) loses precision near 0: use the vector part of p* q instead
    p = p / np.linalg.norm(p)
    q = q / np.linalg.norm(q)
    w = p[0] * q[1:] - q[0] * p[1:] - np.cross(p[1:], q[1:])
    return 2 * np.arctan2(np.linalg.norm(w), d)
