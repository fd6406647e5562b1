from __future__ import annotations

import math

import numpy as np
import pytest

from sim.client import make_client
from sim.kinematics import LegKinematics
from sim.perception import (
    CameraConfig,
    DepthCameraPerception,
    GroundTruthPerception,
    RegionConfig,
    e_from_heights,
)
from sim.robot import load_robot
from sim.terrain import TerrainConfig, make_terrain

# Poses (x, y, yaw) and body heights the camera is checked at.
POSES = [(0.0, 0.0, 0.0), (0.4, -0.3, 0.7), (-0.5, 0.6, -2.4)]
POSE_IDS = ["origin", "turned-left", "turned-back"]


def add_ground(client) -> int:
    # TinyRenderer does not draw a plane: a thin box with its top at z = 0 is the ground.
    visual = client.createVisualShape(
        client.GEOM_BOX, halfExtents=[20.0, 20.0, 0.005], visualFramePosition=[0, 0, -0.005]
    )
    return client.createMultiBody(0, client.createCollisionShape(client.GEOM_PLANE), visual)


def add_boxes(client, obstacles: np.ndarray) -> None:
    """Static visual boxes for rows [cx, cy, size_x, size_y, height] standing on z = 0."""
    for cx, cy, sx, sy, h in obstacles:
        visual = client.createVisualShape(client.GEOM_BOX, halfExtents=[sx / 2, sy / 2, h / 2])
        client.createMultiBody(0, -1, visual, basePosition=[cx, cy, h / 2])


def box_field(height_m: float, side_m: float = 0.15, pitch_m: float = 0.25) -> np.ndarray:
    """A regular field of square boxes over 5 m x 5 m around the origin."""
    centres = np.arange(-2.5, 2.5 + 1e-9, pitch_m)
    cx, cy = np.meshgrid(centres, centres)
    n = cx.size
    return np.stack(
        [cx.ravel(), cy.ravel(), np.full(n, side_m), np.full(n, side_m), np.full(n, height_m)],
        axis=1,
    )


@pytest.fixture(scope="module")
def client():
    client = make_client()
    yield client
    client.disconnect()


def scene(client, obstacles: np.ndarray, body_height_m: float = 0.2) -> int:
    """Reset the world: ground, boxes and the standing robot; returns the robot's body id."""
    client.resetSimulation()
    add_ground(client)
    add_boxes(client, obstacles)
    robot = load_robot(client, base_position=(0.0, 0.0, body_height_m))
    angles = LegKinematics().standing_pose(body_height_m).reshape(-1)
    for joint, angle in zip(robot.joint_indices, angles, strict=True):
        client.resetJointState(robot.body_id, joint, float(angle))
    return robot.body_id


def place(client, robot_id: int, pose, body_height_m: float = 0.2, pitch_rad: float = 0.0):
    x, y, yaw = pose
    orientation = client.getQuaternionFromEuler([0.0, pitch_rad, yaw])
    client.resetBasePositionAndOrientation(robot_id, [x, y, body_height_m], orientation)


@pytest.mark.parametrize("height", [0.01, 0.025, 0.05, 0.1], ids=lambda h: f"H={h}")
@pytest.mark.parametrize("body_height", [0.12, 0.24], ids=lambda h: f"h={h}")
def test_camera_estimate_matches_known_obstacle_height(client, height, body_height):
    field = box_field(height)
    robot = scene(client, field, body_height)
    camera = DepthCameraPerception()
    truth = GroundTruthPerception(field)
    for pose in POSES:
        place(client, robot, pose, body_height)
        estimate = camera.estimate(client, robot, pose)
        assert abs(estimate - height) <= max(0.2 * height, 0.005), pose
        assert truth.estimate(client, robot, pose) == pytest.approx(height)


@pytest.mark.parametrize("body_height", [0.12, 0.2, 0.24], ids=lambda h: f"h={h}")
def test_flat_ground_gives_zero_and_tilt_is_accounted_for(client, body_height):
    robot = scene(client, np.zeros((0, 5)), body_height)
    camera = DepthCameraPerception()
    for pose in POSES:
        for pitch in (0.0, math.radians(8.0), math.radians(-8.0)):
            place(client, robot, pose, body_height, pitch)
            heightmap = camera.heightmap(client, robot, pose)
            assert heightmap.observed_fraction > 0.6
            assert np.nanmax(np.abs(heightmap.heights)) < 1e-3
            assert heightmap.e() == 0.0


def test_the_robots_own_legs_are_not_obstacles(client):
    robot = scene(client, np.zeros((0, 5)))
    # Swing the front legs forward and stretch them out over the region, feet up.
    angles = LegKinematics().standing_pose(0.2).copy()
    angles[[0, 5], 0] = [-math.radians(25.0), math.radians(25.0)]  # legs 1 LF and 6 RF
    angles[[0, 5], 1] = 0.0
    angles[[0, 5], 2] = math.radians(30.0)
    for joint, angle in zip(load_joint_indices(client, robot), angles.reshape(-1), strict=True):
        client.resetJointState(robot, joint, float(angle))
    camera = DepthCameraPerception()
    pose = (0.0, 0.0, 0.0)
    # Control: the legs are in view, above the ground, inside the region.
    world, segmentation = camera.render(client, robot)
    leg_points = world[segmentation == robot]
    region = camera.region
    in_region = (
        (leg_points[:, 0] > region.front_m)
        & (leg_points[:, 0] < region.front_m + region.radius_m)
        & (np.abs(leg_points[:, 1]) < region.half_width_m)
        & (leg_points[:, 2] > 0.01)
    )
    assert in_region.sum() >= 10
    assert camera.estimate(client, robot, pose) == 0.0


def load_joint_indices(client, robot_id: int) -> list[int]:
    names = {
        client.getJointInfo(robot_id, j)[1].decode(): j
        for j in range(client.getNumJoints(robot_id))
    }
    return [names[f"leg{i}_{kind}"] for i in range(1, 7) for kind in ("base", "shoulder", "elbow")]


@pytest.mark.parametrize("wall_height", [0.35, 0.5], ids=["wall-0.35", "wall-0.5"])
def test_walls_are_excluded(client, wall_height):
    # A wall across the far half of the region, low boxes in the near half.
    wall = np.array([[1.05, 0.0, 0.4, 2.0, wall_height]])
    boxes = np.array([[0.62, y, 0.12, 0.12, 0.05] for y in (-0.3, 0.0, 0.3)])
    camera = DepthCameraPerception()
    for obstacles, expected in ((wall, 0.0), (np.concatenate([wall, boxes]), 0.05)):
        robot = scene(client, obstacles)
        pose = (0.0, 0.0, 0.0)
        assert camera.estimate(client, robot, pose) == pytest.approx(expected, abs=0.005)
        truth = GroundTruthPerception(obstacles)
        assert truth.estimate(client, robot, pose) == pytest.approx(expected)


def test_camera_agrees_with_ground_truth_on_a_poisson_terrain(client):
    terrain = make_terrain(
        TerrainConfig(kind="obstacles", obstacle_height_m=0.05, seed=3, clear_radius_m=0.0)
    )
    client.resetSimulation()
    terrain.build(client)
    robot = load_robot(client, base_position=(0.0, 0.0, 0.2))
    angles = LegKinematics().standing_pose(0.2).reshape(-1)
    for joint, angle in zip(load_joint_indices(client, robot.body_id), angles, strict=True):
        client.resetJointState(robot.body_id, joint, float(angle))
    camera = DepthCameraPerception()
    truth = GroundTruthPerception(terrain.obstacles)
    rng = np.random.default_rng(0)
    agree = 0
    trials = 30
    for _ in range(trials):
        pose = (*rng.uniform(-2.5, 2.5, size=2), rng.uniform(-math.pi, math.pi))
        place(client, robot.body_id, pose)
        e_cam = camera.estimate(client, robot.body_id, pose)
        e_true = truth.estimate(client, robot.body_id, pose)
        agree += abs(e_cam - e_true) <= max(0.2 * e_true, 0.005)
    # Misses are obstacles that only graze the region's corners hidden by the front legs.
    assert agree >= 0.85 * trials


def test_ground_truth_region_is_the_strip_ahead():
    region = RegionConfig()
    box = np.array([[0.0, 0.0, 0.1, 0.1, 0.04]])
    for xb, yb, inside in [
        (0.6, 0.0, True),
        (1.0, 0.45, True),
        (0.45, 0.0, False),  # under the front feet
        (1.15, 0.0, False),  # beyond 0.5 m
        (0.8, 0.6, False),  # beside the strip
        (-0.8, 0.0, False),  # behind
    ]:
        for yaw in (0.0, 1.0, -2.5):
            c, s = math.cos(yaw), math.sin(yaw)
            obstacles = box.copy()
            obstacles[0, :2] = [1.0 + c * xb - s * yb, 2.0 + s * xb + c * yb]
            e = GroundTruthPerception(obstacles, region=region).estimate(None, -1, (1.0, 2.0, yaw))
            assert e == (pytest.approx(0.04) if inside else 0.0), (xb, yb, yaw)


def test_ground_truth_noise_is_seeded_and_nonnegative():
    field = box_field(0.05)
    pose = (0.0, 0.0, 0.0)
    a = GroundTruthPerception(field, noise_std_m=0.01, seed=7)
    b = GroundTruthPerception(field, noise_std_m=0.01, seed=7)
    draws_a = np.array([a.estimate(None, -1, pose) for _ in range(400)])
    draws_b = np.array([b.estimate(None, -1, pose) for _ in range(400)])
    np.testing.assert_array_equal(draws_a, draws_b)
    assert draws_a.mean() == pytest.approx(0.05, abs=0.002)
    assert draws_a.std() == pytest.approx(0.01, rel=0.15)
    flat = GroundTruthPerception(np.zeros((0, 5)), noise_std_m=0.01, seed=1)
    assert min(flat.estimate(None, -1, pose) for _ in range(100)) >= 0.0


def test_e_from_heights_definition():
    region = RegionConfig(cell_m=0.1, radius_m=0.5, half_width_m=0.5)  # 5 x 10 cells
    heights = np.zeros(region.shape)
    assert e_from_heights(heights, region) == 0.0
    heights[0, 0], heights[1, 1] = 0.02, 0.06
    heights[4, 0] = 0.004  # below the 5 mm threshold: ground
    heights[2, 2] = np.nan  # unknown: ignored
    assert e_from_heights(heights, region) == pytest.approx(0.04)
    # A wall cell and its 8 neighbours are not obstacles.
    heights[3, 7] = 0.45
    heights[2, 6], heights[4, 8], heights[3, 9] = 0.2, 0.2, 0.2
    assert e_from_heights(heights, region) == pytest.approx((0.02 + 0.06 + 0.2) / 3)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"width_px": 0}, "width_px"),
        ({"vertical_fov_deg": 200.0}, "vertical_fov_deg"),
        ({"near_m": 1.0, "far_m": 0.5}, "far_m"),
        ({"mount_xyz_m": (0.0, math.nan, 0.0)}, "mount_xyz_m"),
    ],
    ids=["width", "fov", "near-far", "mount"],
)
def test_camera_config_rejects_bad_values(kwargs, field):
    with pytest.raises(ValueError, match=field):
        CameraConfig(**kwargs)


def test_config_documents_the_fov():
    config = CameraConfig()
    assert config.horizontal_fov_deg == pytest.approx(89.0, abs=0.5)
    with pytest.raises(ValueError, match="obstacles"):
        GroundTruthPerception(np.array([[0.0, 0.0, 0.1, 0.1, math.inf]]))


def test_box_faces_are_dropped_so_points_are_on_ground_or_tops(client):
    boxes = np.array([[0.8, 0.0, 0.3, 0.3, 0.2], [0.7, 0.4, 0.2, 0.1, 0.08]])
    robot = scene(client, boxes)
    camera = DepthCameraPerception()
    points = camera.points(client, robot)
    on_boxes = points[np.abs(points[:, 1]) < 0.6]
    between = (on_boxes[:, 2] > 0.002) & (np.abs(on_boxes[:, 2] - 0.08) > 0.002)
    between &= np.abs(on_boxes[:, 2] - 0.2) > 0.002
    assert not between.any()
    assert (np.abs(on_boxes[:, 2] - 0.2) < 0.002).sum() >= 20  # the tall box's top is seen
    assert camera.estimate(client, robot, (0.0, 0.0, 0.0)) == pytest.approx(
        GroundTruthPerception(boxes).estimate(client, robot, (0.0, 0.0, 0.0)), rel=0.1
    )
