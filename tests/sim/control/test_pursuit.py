from __future__ import annotations

import math

import numpy as np
import pytest

from sim.control.pursuit import PurePursuit, PurePursuitConfig, pure_pursuit_curvature
from sim.world.paths import BUILTIN_PATHS, Path, builtin_path, crosstrack_samples, reached_end


def straight_path(length_m: float = 10.0) -> Path:
    x = np.linspace(0.0, length_m, int(length_m / 0.05) + 1)
    return Path("straight", np.stack([x, np.zeros_like(x)], axis=1))


def circle_path(radius_m: float, sweep_rad: float = 1.5 * math.pi, left: bool = True) -> Path:
    theta = np.linspace(0.0, sweep_rad, int(radius_m * sweep_rad / 0.02) + 1)
    sign = 1.0 if left else -1.0
    xy = np.stack([radius_m * np.sin(theta), sign * radius_m * (1 - np.cos(theta))], axis=1)
    return Path("circle", xy)


@pytest.mark.parametrize("lookahead", [0.5, 1.0, 2.0], ids=lambda v: f"Ld={v}")
def test_straight_line_ahead_gives_zero_curvature(lookahead):
    pursuit = PurePursuit(straight_path(), PurePursuitConfig(lookahead_m=lookahead))
    assert pursuit.curvature((1.0, 0.0, 0.0)) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(pursuit.goal, [1.0 + lookahead, 0.0], atol=1e-12)
    assert pursuit.progress_m == pytest.approx(1.0)


@pytest.mark.parametrize(
    "radius, left",
    [(2.5, True), (1.0, True), (5.0, True), (2.5, False)],
    ids=["R2.5-left", "R1-left", "R5-left", "R2.5-right"],
)
def test_on_a_circle_curvature_is_one_over_radius(radius, left):
    path = circle_path(radius, left=left)
    pursuit = PurePursuit(path, PurePursuitConfig(lookahead_m=0.8))
    sign = 1.0 if left else -1.0
    for arc_m in (0.5, 1.5, 2.5, 3.5):  # walk along the circle, tangent to it
        theta = arc_m / radius
        pose = (radius * math.sin(theta), sign * radius * (1 - math.cos(theta)), sign * theta)
        kappa = pursuit.curvature(pose)
        assert kappa == pytest.approx(sign / radius, rel=2e-3)
        assert np.linalg.norm(pursuit.goal - pose[:2]) == pytest.approx(0.8, abs=1e-9)


@pytest.mark.parametrize(
    "goal, expected_sign",
    [((-1.0, 0.5), 1.0), ((-1.0, -0.5), -1.0), ((-1.0, 0.0), 1.0), ((0.0, -1.0), -1.0)],
    ids=["behind-left", "behind-right", "dead-behind", "abeam-right"],
)
def test_goal_behind_turns_maximally_towards_its_side(goal, expected_sign):
    kappa = pure_pursuit_curvature(goal, (0.0, 0.0, 0.0), distance_m=1.0)
    assert kappa == pytest.approx(expected_sign * 2.0)


def test_curvature_is_continuous_at_ninety_degrees_and_rotates_with_the_pose():
    just_ahead = pure_pursuit_curvature((1e-6, 1.0), (0.0, 0.0, 0.0))
    just_behind = pure_pursuit_curvature((-1e-6, 1.0), (0.0, 0.0, 0.0))
    assert just_ahead == pytest.approx(just_behind, abs=1e-5)
    # Same geometry rotated and shifted: same curvature.
    yaw = 1.1
    goal_body = np.array([0.8, 0.3])
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    kappa_world = pure_pursuit_curvature(rot @ goal_body + [2.0, -1.0], (2.0, -1.0, yaw))
    assert kappa_world == pytest.approx(pure_pursuit_curvature(goal_body, (0.0, 0.0, 0.0)))
    assert kappa_world == pytest.approx(2 * 0.3 / np.sum(goal_body**2))


def test_goal_behind_on_a_path_turns_back():
    pursuit = PurePursuit(straight_path(), PurePursuitConfig(lookahead_m=1.0))
    # Robot on the path facing backwards (-x) with a small offset to the left.
    kappa = pursuit.curvature((2.0, 0.1, math.pi))
    # The goal (~(3, 0)) is behind the robot and on its left (-y is its left): turn left, hard.
    assert kappa == pytest.approx(2.0)


def test_near_the_end_the_goal_is_the_end():
    path = straight_path(3.0)
    pursuit = PurePursuit(path, PurePursuitConfig(lookahead_m=1.0))
    kappa = pursuit.curvature((2.5, 0.2, 0.0))
    np.testing.assert_allclose(pursuit.goal, path.end)
    goal_body = path.end - [2.5, 0.2]
    alpha = math.atan2(goal_body[1], goal_body[0])
    assert kappa == pytest.approx(2 * math.sin(alpha) / 1.0)  # L_d kept: bounded near the end


def test_far_from_the_path_the_goal_is_the_closest_point():
    pursuit = PurePursuit(straight_path(), PurePursuitConfig(lookahead_m=1.0))
    kappa = pursuit.curvature((3.0, 2.0, 0.0))
    np.testing.assert_allclose(pursuit.goal, [3.0, 0.0], atol=1e-9)
    assert kappa == pytest.approx(-2.0 / 2.0)  # abeam right at distance 2 m: maximal, true distance


def test_progress_does_not_jump_to_a_later_part_of_a_looping_path():
    # A hairpin: out along y = 0, back along y = 0.6. Start near the outbound leg.
    out = np.stack([np.linspace(0, 4, 81), np.zeros(81)], axis=1)
    back = np.stack([np.linspace(4, 0, 81), np.full(81, 0.6)], axis=1)
    path = Path("hairpin", np.concatenate([out, [[4.3, 0.3]], back]))
    pursuit = PurePursuit(path, PurePursuitConfig(lookahead_m=0.8))
    pursuit.curvature((0.2, 0.0, 0.0))
    # Closest point overall is on the return leg (0.1 m away) but progress stays outbound.
    kappa = pursuit.curvature((1.0, 0.5, 0.0))
    assert pursuit.progress_m == pytest.approx(1.0, abs=1e-9)
    assert pursuit.goal[1] == pytest.approx(0.0) and pursuit.goal[0] > 1.0
    assert kappa < 0
    # Progress never goes backwards.
    pursuit.curvature((0.5, 0.0, 0.0))
    assert pursuit.progress_m == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan], ids=["zero", "neg", "inf", "nan"])
def test_config_rejects_bad_lookahead(bad):
    with pytest.raises(ValueError, match="lookahead_m"):
        PurePursuitConfig(lookahead_m=bad)


def test_bad_pose_is_rejected():
    pursuit = PurePursuit(straight_path())
    with pytest.raises(ValueError, match="pose"):
        pursuit.curvature((0.0, math.nan, 0.0))
    with pytest.raises(ValueError, match="pose"):
        pursuit.curvature((0.0, 0.0))


def follow_with_a_unicycle(
    path: Path, config: PurePursuitConfig, speed: float, max_curvature: float
) -> tuple[bool, np.ndarray]:
    """Kinematic unicycle (m/s, 1/m), curvature replanned at 1 Hz (zero-order hold)."""
    pursuit = PurePursuit(path, config)
    x, y, yaw = 0.0, 0.0, path.start_heading()
    dt, kappa, rows = 0.05, 0.0, []
    for step in range(int(60.0 / dt)):
        if step % 20 == 0:
            kappa = float(np.clip(pursuit.curvature((x, y, yaw)), -max_curvature, max_curvature))
        rows.append((step * dt, x, y, yaw))
        if reached_end(path, (x, y)):
            return True, np.array(rows)
        x, y, yaw = (
            x + speed * math.cos(yaw) * dt,
            y + speed * math.sin(yaw) * dt,
            yaw + speed * kappa * dt,
        )
    return False, np.array(rows)


# The baseline robot: ~0.5 m/s and no tighter than r ~ 1.85 m (kappa <= 0.54 /m), and a
# slower robot that can turn tighter.
ROBOTS = pytest.mark.parametrize(
    "speed, max_curvature", [(0.5, 0.54), (0.2, 1.0)], ids=["baseline-like", "slow-agile"]
)


@ROBOTS
@pytest.mark.parametrize("number", BUILTIN_PATHS, ids=[f"path{n}" for n in BUILTIN_PATHS])
def test_default_lookahead_follows_every_builtin_path_with_a_unicycle(number, speed, max_curvature):
    path = builtin_path(number)
    for target in (path, path.mirrored()):
        success, trajectory = follow_with_a_unicycle(
            target, PurePursuitConfig(), speed, max_curvature
        )
        assert success
        assert crosstrack_samples(target, trajectory).mean() < 0.25
