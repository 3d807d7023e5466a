"""Eclipse fraction (conical shadow, penumbra) against two independent numerical integrations:
  1. the overlap of the two apparent disks integrated on a grid in the angular plane (the same
     geometric model as Montenbruck & Gill's closed form): agreement within 5e-4;
  2. ray casting: rays from the satellite to a grid over the solar disk (gnomonic tangent plane),
     each tested against the Earth sphere; the true geometry, which the planar-disk model
     approximates: agreement within 3e-3 (the flattening of the Earth's limb across the 0.5 deg
     solar disk).
plus exact points: sunlit (1), umbra (0), annular beyond the umbra's apex.
"""
import numpy as np
import pytest

from classhil.core import sun

RE = 6378.137
RS = 695700.0
AU = 149597870.7
R_SUN = np.array([AU, 0.0, 0.0])


def _disks(r_sat):
    d = R_SUN - r_sat
    a = np.arcsin(RS / np.linalg.norm(d))
    b = np.arcsin(RE / np.linalg.norm(r_sat))
    c = np.arctan2(np.linalg.norm(np.cross(-r_sat, d)), np.dot(-r_sat, d))
    return a, b, c


def planar_fraction(a, b, c, n=701):
    u = np.linspace(-a, a, n)
    X, Y = np.meshgrid(u, u)
    in_sun = X ** 2 + Y ** 2 <= a * a
    covered = (X - c) ** 2 + Y ** 2 <= b * b
    return 1.0 - np.count_nonzero(in_sun & covered) / np.count_nonzero(in_sun)


def raycast_fraction(r_sat, n=401):
    d = R_SUN - r_sat
    dist = np.linalg.norm(d)
    s_hat = d / dist
    e1 = np.cross(s_hat, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(s_hat, e1)
    ta = RS / np.sqrt(dist ** 2 - RS ** 2)             # tan of the apparent radius
    u = np.linspace(-ta, ta, n)
    U, W = np.meshgrid(u, u)
    m = U ** 2 + W ** 2 <= ta * ta
    dirs = s_hat + U[m, None] * e1 + W[m, None] * e2
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    wgt = (1.0 + U[m] ** 2 + W[m] ** 2) ** -1.5        # solid angle per tangent-plane cell
    pd = dirs @ r_sat
    hit = (pd < 0) & (pd ** 2 - (r_sat @ r_sat - RE ** 2) >= 0)
    return 1.0 - wgt[hit].sum() / wgt.sum()


def _ring(rmag, thetas):
    """Satellites at distance rmag, angle theta (rad) from the anti-Sun direction."""
    return [rmag * np.array([-np.cos(t), np.sin(t), 0.0]) for t in thetas]


def test_sunlit_and_umbra_points():
    assert sun.eclipse_fraction([7000.0, 0, 0], R_SUN) == 1.0                 # sub-solar side
    assert sun.eclipse_fraction([0.0, 7000.0, 0], R_SUN) == 1.0               # terminator, well lit
    assert sun.eclipse_fraction([-7000.0, 0, 0], R_SUN) == 0.0                # behind the Earth
    assert sun.eclipse_fraction([-42164.0, 6000.0, 0], R_SUN) == 0.0          # GEO, in the umbra
    assert sun.eclipse_fraction([-7000.0, 7000.0, 0], R_SUN) == 1.0
    assert sun.eclipse_fraction([0.0, 0.0, 0.0], R_SUN) == 0.0                # inside the Earth


@pytest.mark.parametrize("rmag", [6778.0, 7500.0, 26560.0, 42164.0])
def test_penumbra_against_numerical_integration(rmag):
    b = np.arcsin(RE / rmag)
    a0 = np.arcsin(RS / AU)
    # the shadow edge: c in (b - a, b + a), c = pi - theta - (tiny parallax); sample across it
    thetas = np.linspace(np.pi - b - 1.2 * a0, np.pi - b + 1.2 * a0, 11)
    worst_planar = worst_ray = 0.0
    seen = []
    for r in _ring(rmag, np.pi - thetas):
        nu = sun.eclipse_fraction(r, R_SUN)
        a, bb, c = _disks(r)
        worst_planar = max(worst_planar, abs(nu - planar_fraction(a, bb, c)))
        worst_ray = max(worst_ray, abs(nu - raycast_fraction(r)))
        seen.append(nu)
    print(f"r = {rmag} km: penumbra vs planar-disk grid {worst_planar:.1e}, vs ray casting {worst_ray:.1e}")
    assert worst_planar < 5e-4
    assert worst_ray < 3e-3
    assert min(seen) == 0.0 and max(seen) == 1.0 and any(0.05 < s < 0.95 for s in seen)
    assert np.all(np.diff(seen) <= 1e-12)     # monotone: darker as the satellite moves into the shadow


def test_annular_beyond_the_umbra_apex():
    # The umbra ends ~1.38e6 km behind the Earth; farther out on the axis the Earth sits inside the
    # solar disk and the fraction is 1 - (b/a)^2.
    r = np.array([-3.0e6, 0.0, 0.0])
    a, b, c = _disks(r)
    nu = sun.eclipse_fraction(r, R_SUN)
    assert abs(nu - (1.0 - (b / a) ** 2)) < 1e-12
    assert abs(nu - raycast_fraction(r)) < 3e-3
    assert 0.0 < nu < 1.0
