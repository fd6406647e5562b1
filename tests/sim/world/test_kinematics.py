from __future__ import annotations

import numpy as np
import pytest

from cpg import DEFAULT_DOMAINS, foot_targets
from sim.world.kinematics import LegKinematics
from sim.world.robot import RobotGeometry


def _workspace_samples(kin: LegKinematics, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = kin.lower.copy(), kin.upper.copy()
    lo[:, 2] = np.maximum(lo[:, 2], 0.05)  # knee-up solutions (elbow in (0, pi))
    hi[:, 2] = np.minimum(hi[:, 2], np.pi - 0.05)
    q = rng.uniform(lo, hi, size=(4 * n, 6, 3))
    # the reachable workspace outside the base-yaw axis (a foot behind the axis would be
    # the same point as the foot in front with the base turned by pi)
    g = kin.geometry
    radial = g.coxa_m + g.upper_m * np.cos(q[..., 1]) + g.lower_m * np.cos(q[..., 1] - q[..., 2])
    return q[np.all(radial > 0.05, axis=1)][:n]


def test_ik_inverts_fk_over_the_reachable_workspace():
    kin = LegKinematics()
    for q in _workspace_samples(kin, 500, seed=0):
        feet = kin.forward(q)
        angles, ok = kin.inverse(feet)
        assert ok.all()
        np.testing.assert_allclose(angles, q, atol=1e-9)
        np.testing.assert_allclose(kin.forward(angles), feet, atol=1e-9)


def test_unreachable_target_is_flagged_and_finite():
    kin = LegKinematics()
    feet = kin.standing_feet(0.2)
    feet[0, 0] += 2.0  # far beyond the 0.72 m reach
    angles, ok = kin.inverse(feet)
    assert not ok[0] and ok[1:].all()
    assert np.all(np.isfinite(angles))


@pytest.mark.parametrize("height", DEFAULT_DOMAINS["h"], ids=lambda h: f"h={h}")
def test_standing_pose_exists_for_every_body_height(height):
    kin = LegKinematics()
    q = kin.standing_pose(height)
    feet = kin.forward(q)
    np.testing.assert_allclose(feet[:, 2], -height, atol=1e-9)
    np.testing.assert_allclose(feet[:, :2], RobotGeometry().nominal_feet_xy, atol=1e-9)
    assert np.all(q >= kin.lower) and np.all(q <= kin.upper)


def test_standing_pose_out_of_reach_raises():
    with pytest.raises(ValueError, match="height_m"):
        LegKinematics().standing_pose(0.9)


def test_compiled_oscillator_path_equals_cpg_foot_targets_plus_ik():
    kin = LegKinematics()
    rng = np.random.default_rng(1)
    for _ in range(50):
        state = rng.uniform([-0.15, -0.2], [0.15, 0.2], size=(6, 2))
        h = float(rng.choice(DEFAULT_DOMAINS["h"]))
        feet = foot_targets(state, RobotGeometry().nominal_feet_xy, h)
        expected, _ = kin.inverse(feet)
        got = kin.oscillators_to_joints(state, h)
        np.testing.assert_allclose(got.reshape(6, 3), expected, atol=1e-12)


def test_compiled_path_checks_shapes():
    with pytest.raises(ValueError, match="state"):
        LegKinematics().oscillators_to_joints(np.zeros((5, 2)), 0.2)
