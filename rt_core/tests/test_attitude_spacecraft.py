"""The spacecraft model: the default CDS 3U CubeSat (0.1 x 0.1 x 0.3405 m, six outward plates, -Z and +Z
end faces, origin at the CoM, uniform-box inertia), the SPD/triangle checks on the inertia (each naming
the key), and a user body frame (axes and origin) applied to every vector and to the inertia."""
import numpy as np
import pytest

from classhil._cffi import load

ffi, lib = load("_core")


def default_sc():
    sc = ffi.new("chl_spacecraft_t *")
    lib.chl_spacecraft_default_3u(sc)
    return sc


def check(sc):
    err = ffi.new("char[256]")
    rc = lib.chl_spacecraft_check(sc, err, 256)
    return rc, ffi.string(err).decode()


def test_default_3u_geometry():
    sc = default_sc()
    assert sc.n_plates == 6 and sc.mass_kg == 4.0
    normals = np.array([list(sc.plate[i].n_b) for i in range(6)])
    cps = np.array([list(sc.plate[i].r_cp_b) for i in range(6)])
    areas = np.array([sc.plate[i].area_m2 for i in range(6)])
    assert np.allclose(np.sort(areas), sorted([0.01, 0.01] + [0.1 * 0.3405] * 4))
    for n, c in zip(normals, cps):                                  # outward: cp along its normal
        assert np.isclose(np.linalg.norm(n), 1) and c @ n > 0
    zfaces = [i for i in range(6) if abs(normals[i][2]) == 1]
    assert sorted(normals[zfaces][:, 2]) == [-1, 1] and np.allclose(np.abs(cps[zfaces][:, 2]), 0.3405 / 2)
    assert np.allclose(sum(areas[i] * normals[i] for i in range(6)), 0)   # closed box
    J = np.array([[sc.J_b[i][j] for j in range(3)] for i in range(3)])
    assert np.allclose(np.diag(J), [4 / 12 * (0.01 + 0.3405**2)] * 2 + [4 / 12 * 0.02])
    assert check(sc)[0] == 0


@pytest.mark.parametrize("J,words", [
    ([[0.03, 0, 0], [0, 0.03, 0], [0, 0, 0]], "positive definite"),
    ([[0.03, 0.001, 0], [0, 0.03, 0], [0, 0, 0.01]], "symmetric"),
    ([[0.05, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], "triangle"),
])
def test_inertia_checks_name_the_key(J, words):
    sc = default_sc()
    for i in range(3):
        for j in range(3):
            sc.J_b[i][j] = J[i][j]
    rc, msg = check(sc)
    assert rc == lib.CHL_E_RANGE and msg.startswith("spacecraft.inertia_kg_m2") and words in msg


def test_user_frame_axes_and_origin():
    sc = default_sc()
    sc.J_b[0][1] = sc.J_b[1][0] = 0.001
    sc.com_b = [0.001, 0.002, 0.003]
    J0 = np.array([[sc.J_b[i][j] for j in range(3)] for i in range(3)])
    p0 = [(np.array(list(sc.plate[i].n_b)), np.array(list(sc.plate[i].r_cp_b))) for i in range(6)]
    C = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], float)          # user x = CDS y, ...
    o = np.array([0.01, -0.02, 0.05])
    assert lib.chl_spacecraft_change_frame(sc, ffi.new("double[3][3]", C.tolist()), list(o)) == 0
    J1 = np.array([[sc.J_b[i][j] for j in range(3)] for i in range(3)])
    assert np.allclose(J1, C @ J0 @ C.T)
    assert np.allclose(list(sc.com_b), C @ (np.array([0.001, 0.002, 0.003]) - o))
    for i, (n, c) in enumerate(p0):
        assert np.allclose(list(sc.plate[i].n_b), C @ n)
        assert np.allclose(list(sc.plate[i].r_cp_b), C @ (c - o))
    bad = np.diag([1.0, 1.0, -1.0])                                  # a reflection is refused
    assert lib.chl_spacecraft_change_frame(sc, ffi.new("double[3][3]", bad.tolist()), [0, 0, 0]) == lib.CHL_E_ARG


def test_user_frame_through_the_configuration():
    """[spacecraft] axes and origin_m (the paper's "any origin offset or axis change") reach the simulation:
    the flat form holds C (p - o) for the CoM and every centre of pressure, C n for every normal, and the
    simulation's inertia is C J C^T (checked against the default CDS 3U values computed here)."""
    import os
    import sys
    sys.path.insert(0, os.path.dirname(__file__))
    from _sim_common import base_config
    from classhil import config
    from classhil.core import Simulation
    C = np.array([[0, 1.0, 0], [-1.0, 0, 0], [0, 0, 1.0]])       # user x = CDS y, user y = CDS -x
    o = np.array([0.01, 0.0, 0.02])                                 # user origin, CDS axes (m)
    doc = base_config(spacecraft={"axes": C.tolist(), "origin_m": o.tolist(), "com_m": [0.001, 0.002, 0.003]})
    flat = {ln.split(" = ")[0]: ln.split(" = ")[1] for ln in config.to_flat(doc).splitlines() if " = " in ln}
    vec = lambda k: np.array(eval(flat[k]))  # noqa: E731 (numbers and lists only)
    assert np.allclose(vec("spacecraft.com_m"), C @ (np.array([0.001, 0.002, 0.003]) - o), atol=1e-15)
    sc = default_sc()
    normals = np.array([list(sc.plate[i].n_b) for i in range(6)])
    cps = np.array([list(sc.plate[i].r_cp_b) for i in range(6)])
    assert np.allclose(vec("plates.normal").reshape(6, 3), normals @ C.T, atol=1e-15)
    assert np.allclose(vec("plates.cp_m").reshape(6, 3), (cps - o) @ C.T, atol=1e-15)
    J = np.array([[sc.J_b[i][j] for j in range(3)] for i in range(3)])
    assert np.allclose(Simulation.from_dict(doc).inertia, C @ J @ C.T, rtol=1e-14, atol=0)
