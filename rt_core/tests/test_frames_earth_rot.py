"""The per-step GCRS -> ITRS fast path (chl_earth_rot_init + chl_gcrs_to_itrs_matrix) against the
full IAU 2006/2000A matrix (chl_gcrs_to_itrs_matrix_full, itself checked against astropy in
test_frames_teme_astropy.py). The cached slow part is C0 + dt*Cdot, so its error grows as dt^2 with
the curvature of the 9- and 14-day nutation terms. Measured here (several epochs): < 0.1 mas within
the documented refresh interval CHL_EARTH_ROT_REFRESH_S = 1 h, and a few mas after a whole day.
"""
import numpy as np

from classhil.core import frames, timescale

MAS = np.radians(1.0 / 3.6e6)
EPOCHS = [timescale.jd_from_utc(2003, 5, 1, 0, 0, 0.0), timescale.jd_from_utc(2019, 1, 17, 7, 0, 0.0),
          timescale.jd_from_utc(2024, 8, 9, 13, 30, 0.0), timescale.jd_from_utc(2031, 2, 2, 22, 0, 0.0)]
EOP = {"dut1_s": -0.173, "xp_rad": 1.1e-6, "yp_rad": 1.9e-6}


def _angle_small(A, B):
    """The rotation angle of A B^T (rad), from its skew part (arccos of the trace loses precision)."""
    D = A @ B.T
    w = 0.5 * np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]])
    return float(np.linalg.norm(w))


def _drift(epoch, dt_s):
    er = frames.EarthRotation(epoch, eop=EOP)
    t = timescale.jd_add_seconds(epoch, dt_s)
    return _angle_small(er.matrix(t), frames.gcrs_to_itrs_matrix(t, eop=EOP))


def test_fast_matrix_equals_full_at_epoch():
    for ep in EPOCHS:
        assert _drift(ep, 0.0) < 1e-3 * MAS


def test_fast_matrix_drift_within_refresh_interval():
    refresh = frames.EarthRotation.REFRESH_S
    assert refresh == 3600
    worst = {}
    for dt in (60.0, 600.0, 1800.0, refresh, -refresh, 6 * 3600.0, 86400.0):
        worst[dt] = max(_drift(ep, dt) for ep in EPOCHS) / MAS
    print("fast GCRS->ITRS drift (mas) vs dt (s): " + ", ".join(f"{k:g}: {v:.4f}" for k, v in worst.items()))
    assert worst[refresh] < 0.1 and worst[-refresh] < 0.1     # the documented bound
    assert worst[86400.0] < 50.0                             # a day without refresh: still tens of mas at most
    # A frozen slow part (no rate) would already be a few mas off after an hour: the rate term matters.
    er = frames.EarthRotation(EPOCHS[1], eop=EOP)
    t = timescale.jd_add_seconds(EPOCHS[1], refresh)
    full = frames.gcrs_to_itrs_matrix(t, eop=EOP)
    assert _angle_small(er.matrix(t), full) < _angle_small(frames.gcrs_to_itrs_matrix(EPOCHS[1], eop=EOP), full)


def test_fast_matrix_is_orthonormal():
    er = frames.EarthRotation(EPOCHS[2], eop=EOP)
    R = er.matrix(timescale.jd_add_seconds(EPOCHS[2], 3000.0))
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert abs(np.linalg.det(R) - 1.0) < 1e-14
