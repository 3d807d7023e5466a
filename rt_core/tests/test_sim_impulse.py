"""The paper's impulse test (Table 2 behaviour), from examples/paper_spin.toml: H in ECI is constant for
the first 100 minutes, then the ECI impulse changes it by exactly T_I * duration in x and y and leaves z
unchanged."""
import os
import sys

import numpy as np
import pytest

from classhil import config
from classhil.core import Simulation
from classhil.paths import EXAMPLES_DIR

sys.path.insert(0, os.path.dirname(__file__))
from _sim_common import quat_to_dcm  # noqa: E402


def test_paper_spin_impulse_changes_h_by_the_impulse_only_in_its_axes():
    doc = config.read_toml(EXAMPLES_DIR / "paper_spin.toml")
    doc["sim"]["env_every"] = 10**9          # torque-free: the environment is not needed every step
    sim = Simulation.from_dict(doc, base_dir=EXAMPLES_DIR)
    H0 = sim.h_inertial
    # Table 1, "expected": H_I = R_Ib J_b omega_b (paper eq. 21-22), computed here from the TOML values
    q = np.array(doc["attitude"]["q"])
    J = np.diag(doc["spacecraft"]["inertia_kg_m2"])
    H_expected = quat_to_dcm(q) @ J @ np.radians(doc["attitude"]["omega_deg_s"])
    print(f"Table 1: expected H_I {H_expected}, simulated {H0}")
    assert np.allclose(H0, H_expected, rtol=0, atol=1e-12 * np.linalg.norm(H_expected))
    t_imp = doc["external_torques"][0]["t_start_min"] * 60.0
    dur = doc["external_torques"][0]["duration_s"]
    T_I = np.array(doc["external_torques"][0]["torque_nm"])
    sim.run_until(t_imp)
    H_before = sim.h_inertial
    assert np.max(np.abs(H_before - H0)) / np.linalg.norm(H0) < 1e-10   # Table 1: conserved for 100 min
    sim.run_until(t_imp + dur)
    assert np.linalg.norm(sim.torques["ext"]) > 0.0             # the last step was inside the window
    sim.step(200)                                               # 1 s after: torque off again
    assert np.linalg.norm(sim.torques["ext"]) == 0.0
    dH = sim.h_inertial - H_before
    expected = T_I * dur                                        # [0.001, -0.00005, 0] kg m^2/s
    print(f"H before {H_before}, after {sim.h_inertial}, change {dH}, expected {expected}")
    assert dH[0] == pytest.approx(expected[0], rel=1e-9)
    assert dH[1] == pytest.approx(expected[1], rel=1e-9)
    assert abs(dH[2]) < 1e-9 * np.linalg.norm(expected)               # z unchanged (1e-12 kg m^2/s)
    H_after = sim.h_inertial
    sim.step(12000)                                             # one more minute torque-free
    assert np.max(np.abs(sim.h_inertial - H_after)) / np.linalg.norm(H_after) < 1e-11


def test_body_frame_external_torque_setter():
    """A constant body torque about a principal axis of a body at rest spins it up as T t / J."""
    doc = config.read_toml(EXAMPLES_DIR / "paper_spin.toml")
    doc.pop("external_torques")
    doc["attitude"]["omega_deg_s"] = [0.0, 0.0, 0.0]
    sim = Simulation.from_dict(doc)
    sim.set_external_torque([0.0, 0.0, 1e-4], frame="body")
    sim.step(2000)                                              # 10 s
    assert sim.omega_b[2] == pytest.approx(1e-4 * 10.0 / 0.0055, rel=1e-12)
    assert np.allclose(sim.omega_b[:2], 0.0, atol=1e-18)
    with pytest.raises(ValueError, match="frame"):
        sim.set_external_torque([0, 0, 1], frame="ned")


def test_run_records_the_trajectory():
    sim = Simulation.from_file(EXAMPLES_DIR / "paper_spin.toml")
    assert sim.duration == 300 * 60.0
    d = sim.run(2.0, every=100)
    assert d["t"].tolist() == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0])
    assert d["q_ib"].shape == (5, 4) and d["h_inertial"].shape == (5, 3)
    assert np.allclose(np.linalg.norm(d["q_ib"], axis=1), 1.0, atol=1e-15)
