"""On-board attitude determination: a multiplicative EKF (magnetometer + gyro) with a batch start.

The state is q_ib (body to inertial) and the gyro bias b (rad/s): seven numbers, six error states
(the paper's seven-state EKF). The reference field direction comes from the flight computer's own
orbit and field model (`reference(t) -> (r_eci, v_eci, b_eci)`), never from the simulation truth.

A magnetometer alone cannot fix the rotation about B at one instant; the field direction turns
in inertial space along the orbit, so the filter is started by a batch solution (Wahba's problem by
SVD) over a window of cycles: each cycle's body-frame field is carried back to the window's start
by integrating the gyros, paired with the inertial reference field at its time.
"""
import numpy as np

from . import quat


def _rotvec_dcm(phi):
    """exp([phi x]) for a rotation vector phi (rad)."""
    a = np.linalg.norm(phi)
    K = quat.skew(phi)
    if a < 1e-9:
        return np.eye(3) + K
    return np.eye(3) + np.sin(a) / a * K + (1 - np.cos(a)) / a**2 * (K @ K)


def wahba(body_vecs, ref_vecs, weights=None):
    """Rotation R (ref = R body) minimising sum w |ref - R body|^2, by SVD (Markley 1988)."""
    b = np.asarray(body_vecs, dtype=float)
    r = np.asarray(ref_vecs, dtype=float)
    w = np.ones(len(b)) if weights is None else np.asarray(weights, dtype=float)
    B = (w[:, None] * r).T @ b
    U, _, Vt = np.linalg.svd(B)
    d = np.linalg.det(U) * np.linalg.det(Vt)
    return U @ np.diag([1.0, 1.0, d]) @ Vt


class AttitudeEKF:
    """Multiplicative EKF; error state [dtheta (body, rad), dbias (rad/s)]."""

    def __init__(self, sigma_gyro=1e-4, sigma_bias=1e-6, sigma_mag=0.02, init_window_s=600.0,
                 init_min_angle_deg=20.0, init_max_rate_deg_s=1.0):
        self.sigma_gyro = sigma_gyro        # rad/s/sqrt(Hz): rate white noise
        self.sigma_bias = sigma_bias        # rad/s^2/sqrt(Hz): bias random walk
        self.sigma_mag = sigma_mag          # rad: direction error of one magnetometer reading
        self.init_window_s = init_window_s
        self.init_min_angle = np.radians(init_min_angle_deg)
        self.init_max_rate = np.radians(init_max_rate_deg_s)   # gyro integration is only trusted below
        self.q = None                       # None until the batch start has succeeded
        self.bias = np.zeros(3)
        self.P = None
        self.t = None
        self._batch = []                    # (t, b_body_unit in window-start body, b_ref_unit)
        self._R_0b = np.eye(3)              # body(t) -> body(window start), from the gyros
        self._omega = np.zeros(3)           # last bias-corrected rate estimate

    @property
    def ready(self):
        return self.q is not None

    @property
    def omega(self):
        return self._omega

    # --- prediction -------------------------------------------------------------------------
    def propagate_to(self, t):
        if self.t is None:
            self.t = t
            return
        dt = t - self.t
        if dt <= 0:
            return
        w = self._omega
        if self.ready:
            self.q = quat.propagate(self.q, w, dt)
            Phi = np.eye(6)
            Phi[:3, :3] = _rotvec_dcm(-w * dt)
            Phi[:3, 3:] = -np.eye(3) * dt
            Q = np.zeros((6, 6))
            Q[:3, :3] = np.eye(3) * (self.sigma_gyro**2 * dt + self.sigma_bias**2 * dt**3 / 3)
            Q[:3, 3:] = Q[3:, :3] = -np.eye(3) * self.sigma_bias**2 * dt**2 / 2
            Q[3:, 3:] = np.eye(3) * self.sigma_bias**2 * dt
            self.P = Phi @ self.P @ Phi.T + Q
        else:
            self._R_0b = self._R_0b @ _rotvec_dcm(w * dt)
        self.t = t

    def gyro(self, t, omega_meas):
        """A (cycle-averaged) gyro reading: the rate used until the next one."""
        self.propagate_to(t)
        self._omega = np.asarray(omega_meas, dtype=float) - self.bias

    # --- correction -------------------------------------------------------------------------
    def magnetometer(self, t, b_meas_b, b_ref_i):
        self.propagate_to(t)
        bm = np.asarray(b_meas_b, dtype=float)
        br = np.asarray(b_ref_i, dtype=float)
        if np.linalg.norm(bm) == 0 or np.linalg.norm(br) == 0:
            return
        bm = bm / np.linalg.norm(bm)
        br = br / np.linalg.norm(br)
        if not self.ready:
            if np.linalg.norm(self._omega) > self.init_max_rate:
                self._batch, self._R_0b = [], np.eye(3)        # still tumbling: start again later
                return
            self._batch_add(t, bm, br)
            return
        pred = quat.to_dcm(self.q).T @ br
        H = np.zeros((3, 6))
        H[:, :3] = quat.skew(pred)
        Rm = np.eye(3) * self.sigma_mag**2
        S = H @ self.P @ H.T + Rm
        K = self.P @ H.T @ np.linalg.inv(S)
        dx = K @ (bm - pred)
        self.q = quat.normalize(quat.multiply(self.q, np.concatenate(([1.0], 0.5 * dx[:3]))))
        self.bias = self.bias + dx[3:]
        self._omega = self._omega - dx[3:]
        IKH = np.eye(6) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ Rm @ K.T

    def _batch_add(self, t, bm, br):
        self._batch.append((t, self._R_0b @ bm, br))
        t0 = self._batch[0][0]
        if t - t0 < self.init_window_s:
            return
        refs = np.array([x[2] for x in self._batch])
        spread = np.arccos(np.clip(refs @ refs[0], -1, 1)).max()
        if spread < self.init_min_angle:
            self._batch.pop(0)                 # not enough geometry yet: slide the window
            return
        R_i0 = wahba([x[1] for x in self._batch], refs)   # body(window start) -> inertial
        self.q = quat.from_dcm(R_i0 @ self._R_0b)         # carried to now
        self.P = np.diag([np.radians(5.0)**2] * 3 + [np.radians(0.05)**2] * 3)
        self._batch = []

    def estimate(self):
        return self.q, self._omega
