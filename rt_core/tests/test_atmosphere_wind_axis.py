"""The wind of the co-rotating atmosphere about the Earth's true rotation axis (chl_atm_vrel_axis)
against astropy: the velocity relative to the rotating Earth is the ITRS velocity of the GCRS state
(astropy differentiates its whole GCRS -> ITRS transform numerically), rotated back to GCRS axes.
Tolerance 2 mm/s: R_ei's third row is the ITRS z axis, off the true rotation axis (CIP) by the
polar motion (~0.3 arcsec here, 7e-4 m/s at |omega x r| ~ 0.5 km/s; measured 8e-4 m/s). The ECI-z
approximation (chl_atm_vrel) is within 3 m/s of it and measurably different (> 0.1 m/s)."""
import numpy as np
import pytest
from astropy.utils import iers

iers.conf.auto_download = False  # never reach the network
import astropy.units as u  # noqa: E402
from astropy.coordinates import GCRS, ITRS, CartesianDifferential, CartesianRepresentation  # noqa: E402
from astropy.coordinates.builtin_frames.utils import get_polar_motion  # noqa: E402
from astropy.time import Time  # noqa: E402

from classhil.core import atmosphere, frames  # noqa: E402


@pytest.mark.filterwarnings("ignore")  # astropy: dates past its bundled IERS table
def test_wind_about_the_true_axis_matches_astropy():
    rng = np.random.default_rng(77)
    worst = worst_z = 0.0
    for iso in ("2003-02-11T10:00:00", "2026-12-14T03:00:00", "2045-06-30T22:15:00"):
        t = Time(iso, scale="utc")
        jd = (t.jd1, t.jd2)
        # astropy's own UT1-UTC and polar motion (bundled table, extrapolated past its end), so
        # that rotating its ITRS velocity back to GCRS uses the same Earth orientation
        xp, yp = get_polar_motion(t)
        eop = {"dut1_s": float(t.delta_ut1_utc), "xp_rad": float(xp), "yp_rad": float(yp)}
        for _ in range(4):
            r = rng.normal(size=3)
            r *= (6378.137 + rng.uniform(300, 1200)) / np.linalg.norm(r)
            v = np.cross(r, rng.normal(size=3))
            v *= 7.6 / np.linalg.norm(v)
            g = GCRS(CartesianRepresentation(r * u.km, differentials=CartesianDifferential(v * u.km / u.s)),
                     obstime=t)
            e = g.transform_to(ITRS(obstime=t))
            v_itrs = e.cartesian.differentials["s"].d_xyz.to_value(u.km / u.s)
            ref = frames.gcrs_to_itrs_matrix(jd, eop).T @ v_itrs
            ours = atmosphere.relative_velocity(r, v, jd_utc=jd, eop=eop)
            worst = max(worst, np.linalg.norm(ours - ref) * 1e3)
            worst_z = max(worst_z, np.linalg.norm(atmosphere.relative_velocity(r, v) - ref) * 1e3)
    print(f"co-rotating wind vs astropy ITRS velocity: true axis {worst:.2e} m/s, ECI-z axis {worst_z:.2f} m/s")
    assert worst < 2e-3
    assert 0.1 < worst_z < 3.0
