from __future__ import annotations

import math

import numpy as np
import pytest

from sim.episodes.env import PathFollowingEnv
from sim.episodes.faults import DepthNoiseWrapper, FaultConfig
from sim.episodes.rollout import EpisodeConfig, run_episode
from sim.world.client import make_client
from sim.world.elevation_map import ElevationMap, ElevationMapConfig
from sim.world.kinematics import LegKinematics
from sim.world.paths import Path
from sim.world.perception import (
    CameraConfig,
    DepthCameraPerception,
    GroundTruthPerception,
    RegionConfig,
    e_from_heights,
    region_cells,
)
from sim.world.robot import load_robot
from sim.world.terrain import TerrainConfig, make_terrain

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
    for cx, cy, sx, sy, h in np.asarray(obstacles)[:, :5]:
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
            camera.reset(0)
            assert camera.estimate(client, robot, pose) == 0.0
            heightmap = camera.heightmap(client, robot, pose)
            assert heightmap.seen_fraction > 0.05  # one frame sees part of the region ahead
            assert np.nanmax(np.abs(heightmap.heights)) < 1e-3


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
    in_region = camera.region.contains_body(leg_points[:, :2]) & (leg_points[:, 2] > 0.01)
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
        camera.reset(0)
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


def test_ground_truth_region_is_the_footprint_and_half_a_metre_around_it():
    region = RegionConfig()
    box = np.array([[0.0, 0.0, 0.05, 0.05, 0.04]])
    for xb, yb, inside in [
        (0.0, 0.0, True),  # under the body
        (1.0, 0.0, True),  # 0.45 m ahead of the footprint's front edge
        (-1.0, 0.3, True),  # behind
        (0.2, -1.0, True),  # beside
        (0.85, 0.85, True),  # diagonal: 0.30 * sqrt(2) = 0.42 m from the corner
        (1.12, 0.0, False),  # beyond 0.5 m (the box's near edge at 1.095 m)
        (0.95, 0.95, False),  # diagonal: 0.57 m from the corner
        (0.0, -1.15, False),
    ]:
        for yaw in (0.0, 1.0, -2.5):
            c, s = math.cos(yaw), math.sin(yaw)
            obstacles = box.copy()
            obstacles[0, :2] = [1.0 + c * xb - s * yb, 2.0 + s * xb + c * yb]
            e = GroundTruthPerception(obstacles, region=region).estimate(None, -1, (1.0, 2.0, yaw))
            assert e == (pytest.approx(0.04) if inside else 0.0), (xb, yb, yaw)


def test_region_cells_are_the_cells_whose_centres_lie_in_the_region():
    region = RegionConfig()
    first, centres, mask = region_cells((0.3, -0.2, 0.4), region)
    cell = region.cell_m
    np.testing.assert_allclose(centres[0, 0], (np.asarray(first) + 0.5) * cell)
    body_x = math.cos(0.4) * (centres[..., 0] - 0.3) + math.sin(0.4) * (centres[..., 1] + 0.2)
    body_y = -math.sin(0.4) * (centres[..., 0] - 0.3) + math.cos(0.4) * (centres[..., 1] + 0.2)
    gap = np.hypot(np.maximum(np.abs(body_x) - 0.55, 0), np.maximum(np.abs(body_y) - 0.55, 0))
    np.testing.assert_array_equal(mask, gap <= 0.5)
    # the area: 1.1^2 + 4 * 1.1 * 0.5 + pi * 0.5^2 = 4.195 m^2
    assert mask.sum() * cell**2 == pytest.approx(1.1**2 + 4 * 0.55 + math.pi * 0.25, rel=0.01)
    assert not mask[0].any() and not mask[-1].any()  # the patch reaches beyond the region


@pytest.mark.parametrize("region", [RegionConfig(), RegionConfig(0.3, (0.4, 0.2), 0.03)])
def test_compiled_region_cells_equal_the_numpy_expression_to_the_bit(region):
    # the compiled pass must do the same floating-point operations as the numpy form
    rng = np.random.default_rng(5)
    hx, hy = region.footprint_half_m
    for x, y, yaw in rng.uniform((-5.0, -5.0, -4.0), (5.0, 5.0, 4.0), (50, 3)):
        first, centres, mask = region_cells((x, y, yaw), region)
        c = region.cell_m
        dx = ((first[0] + np.arange(mask.shape[0]) + 0.5) * c - x)[:, None]
        dy = ((first[1] + np.arange(mask.shape[1]) + 0.5) * c - y)[None, :]
        cos, sin = math.cos(yaw), math.sin(yaw)
        gx = np.maximum(np.abs(cos * dx + sin * dy) - hx, 0.0)
        gy = np.maximum(np.abs(-sin * dx + cos * dy) - hy, 0.0)
        np.testing.assert_array_equal(mask, gx * gx + gy * gy <= region.margin_m**2)
        np.testing.assert_array_equal(centres[..., 0], np.broadcast_to(x + dx, mask.shape))
        np.testing.assert_array_equal(centres[..., 1], np.broadcast_to(y + dy, mask.shape))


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
    region = RegionConfig(cell_m=0.1)
    heights = np.zeros((5, 10))
    assert e_from_heights(heights, region) == 0.0
    heights[0, 0], heights[1, 1] = 0.02, 0.06
    heights[4, 0] = 0.004  # below the 5 mm threshold: ground
    heights[2, 2] = np.nan  # unseen: left out
    assert e_from_heights(heights, region) == pytest.approx(0.04)
    # A wall cell and its 8 neighbours are not obstacles.
    heights[3, 7] = 0.45
    heights[2, 6], heights[4, 8], heights[3, 9] = 0.2, 0.2, 0.2
    assert e_from_heights(heights, region) == pytest.approx((0.02 + 0.06 + 0.2) / 3)
    # Only the masked cells count; a wall outside the mask still excludes its neighbours.
    mask = np.ones((5, 10), dtype=bool)
    mask[:, 7:] = False
    assert e_from_heights(heights, region, mask) == pytest.approx(0.04)
    mask[2, 6] = True
    assert e_from_heights(heights, region, mask) == pytest.approx(0.04)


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


# --- the fused elevation map -----------------------------------------------------------

# A hand-built terrain: boxes of known size and height along the walk below.
KNOWN_BOXES = np.array(
    [
        [0.9, 0.0, 0.30, 0.30, 0.10],
        [1.6, 0.45, 0.20, 0.40, 0.05],
        [2.3, -0.4, 0.25, 0.25, 0.15],
        [2.2, 0.6, 0.15, 0.15, 0.025],
    ]
)
# The robot walks along +x from the origin, 0.25 m between frames.
WALK = [(0.25 * k, 0.0, 0.0) for k in range(9)]


def true_height_range(centres: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of the true terrain height over each closed cell (a 9 x 9 grid of
    samples from 1 um outside its edges: a box face on a cell edge belongs to both cells)."""
    offsets = (np.arange(9) / 8.0 - 0.5) * (cell + 2e-6)
    ox, oy = np.meshgrid(offsets, offsets)
    pts = centres[:, None, :] + np.stack([ox.ravel(), oy.ravel()], axis=1)[None]
    truth = GroundTruthPerception(KNOWN_BOXES)
    heights = truth.heights_at_points(pts.reshape(-1, 2)).reshape(len(centres), -1)
    return heights.min(axis=1), heights.max(axis=1)


def walk(client, robot, camera, poses=WALK):
    for pose in poses:
        place(client, robot, pose)
        camera.observe(client, robot, pose)


def test_map_heights_in_seen_cells_are_within_5_mm_of_the_terrain(client):
    robot = scene(client, KNOWN_BOXES)
    camera = DepthCameraPerception()
    walk(client, robot, camera)
    grid = camera.map
    seen = np.isfinite(grid.heights)
    a, b = np.nonzero(seen)
    cell = grid.config.cell_m
    centres = (np.stack([a, b], axis=1) + np.asarray(grid.origin) + 0.5) * cell
    lo, hi = true_height_range(centres, cell)
    values = grid.heights[seen]
    assert seen.sum() > 5000
    # a cell holds the highest point seen in it: between the lowest and highest terrain
    # in the cell, within 5 mm
    assert np.all(values >= lo - 0.005) and np.all(values <= hi + 0.005)
    # cells wholly on one surface (ground or a box top) are within 5 mm of it
    uniform = hi - lo < 1e-9
    assert uniform.sum() > 0.9 * seen.sum()
    assert np.max(np.abs(values[uniform] - lo[uniform])) <= 0.005
    # every box top was seen
    for cx, cy, _, _, h in KNOWN_BOXES:
        assert grid.height_at(np.array([cx, cy])) == pytest.approx(h, abs=0.005)


def test_cells_the_camera_never_saw_are_marked_unseen(client):
    robot = scene(client, KNOWN_BOXES)
    camera = DepthCameraPerception()
    walk(client, robot, camera, WALK[:1])
    grid = camera.map
    # behind and under the robot at the start: never in view
    behind = grid.height_at(np.array([[x, y] for x in (-1.0, -0.5, 0.0) for y in (-0.5, 0, 0.5)]))
    assert np.all(np.isnan(behind))
    # the shadow right behind the 0.1 m box, hidden from a camera ~0.45 m above the ground
    assert np.isnan(grid.height_at(np.array([1.07, 0.0])))
    # and the estimate at the start counts them as unseen, not as flat ground
    camera.estimate(client, robot, WALK[0])
    assert 0.1 < camera.last_seen_fraction < 0.6


def test_map_remembers_what_it_saw_when_the_camera_looks_away(client):
    robot = scene(client, KNOWN_BOXES)
    camera = DepthCameraPerception()
    walk(client, robot, camera, WALK[:5])  # up to x = 1.0 m: the first box is under the body
    before = camera.map.heights.copy()
    assert camera.map.height_at(np.array([0.9, 0.0])) == pytest.approx(0.10, abs=0.005)
    turned = (1.0, 0.0, math.pi)
    place(client, robot, turned)
    camera.observe(client, robot, turned)  # now it looks back towards the start
    after = camera.map.heights
    ahead = np.zeros(before.shape, dtype=bool)
    a0 = int(np.floor(1.3 / camera.map.config.cell_m)) - camera.map.origin[0]
    ahead[a0:, :] = True  # x >= 1.3 m: behind the turned robot, out of its view
    kept = ahead & np.isfinite(before)
    assert kept.sum() > 1000
    np.testing.assert_array_equal(after[kept], before[kept])
    # the box under the body is still known, so E (turned, ground truth: 0.1 m box under
    # the body and 0.05 m box behind) is measured from memory
    truth = GroundTruthPerception(KNOWN_BOXES)
    e_cam = camera.estimate(client, robot, turned)
    e_true = truth.estimate(client, robot, turned)
    assert e_true > 0.05
    assert e_cam == pytest.approx(e_true, abs=0.005)


@pytest.mark.parametrize("height", [0.025, 0.05, 0.1], ids=lambda h: f"H={h}")
def test_fused_e_matches_ground_truth_on_terrains_of_known_height(client, height):
    field = box_field(height)
    robot = scene(client, field)
    camera = DepthCameraPerception()
    truth = GroundTruthPerception(field)
    for pose in [(-1.0 + 0.25 * k, 0.1 * k, 0.05 * k) for k in range(8)]:
        place(client, robot, pose)
        camera.observe(client, robot, pose)
        assert camera.estimate(client, robot, pose) == pytest.approx(height, abs=0.005)
        assert truth.estimate(client, robot, pose) == pytest.approx(height)
    assert camera.last_seen_fraction > 0.3


def test_elevation_map_scrolls_with_the_robot_and_keeps_what_stays_in_the_window():
    grid = ElevationMap(ElevationMapConfig(cell_m=0.1, window_m=4.0))  # 40 x 40 cells
    grid.integrate(np.array([[0.05, 0.05, 0.2], [1.55, -0.45, 0.3], [0.05, 0.05, 0.1]]), (0, 0))
    assert grid.height_at(np.array([0.05, 0.05])) == pytest.approx(0.2)  # highest point
    assert grid.height_at(np.array([1.55, -0.45])) == pytest.approx(0.3)
    assert np.isnan(grid.height_at(np.array([0.5, 0.5])))
    grid.integrate(np.zeros((0, 3)), (0.9, 0.0))  # within a quarter window: no scroll
    assert grid.origin == (-20, -20)
    grid.integrate(np.array([[3.05, 0.05, 0.05]]), (1.5, 0.0))  # scrolls by 15 cells
    assert grid.origin == (-5, -20)
    assert grid.height_at(np.array([1.55, -0.45])) == pytest.approx(0.3)  # kept
    assert grid.height_at(np.array([3.05, 0.05])) == pytest.approx(0.05)
    grid.integrate(np.array([[0.05, 0.05, 0.0]]), (1.5, 0.0))  # a new frame replaces
    assert grid.height_at(np.array([0.05, 0.05])) == pytest.approx(0.0)
    grid.integrate(np.zeros((0, 3)), (30.0, 0.0))  # far away: everything forgotten
    assert grid.seen_fraction == 0.0
    with pytest.raises(ValueError, match="window_m"):
        ElevationMapConfig(cell_m=0.1, window_m=0.2)


def test_depth_noise_is_per_pixel_seeded_and_reset_clears_the_map(client):
    robot = scene(client, KNOWN_BOXES)
    place(client, robot, WALK[0])
    clean, _ = DepthCameraPerception().render(client, robot)
    noisy = DepthCameraPerception(depth_noise_m=0.01, seed=3)
    a, _ = noisy.render(client, robot)
    noisy.reset(3)
    b, _ = noisy.render(client, robot)
    np.testing.assert_array_equal(a, b)  # same seed, same noise
    noisy.reset(4)
    c, _ = noisy.render(client, robot)
    assert not np.array_equal(a, c)
    _, forward, _ = noisy.camera_pose(client, robot)
    depth_error = (a - clean) @ forward  # along the optical axis
    ground = np.isfinite(depth_error) & (np.abs(depth_error) < 0.1)
    assert np.std(depth_error[ground]) == pytest.approx(0.01, rel=0.1)
    noisy.observe(client, robot, WALK[0])
    assert noisy.map.seen_fraction > 0
    noisy.reset(0)
    assert noisy.map.seen_fraction == 0.0 and noisy.frames == 0
    with pytest.raises(ValueError, match="depth_noise_m"):
        DepthCameraPerception(depth_noise_m=-0.1)
    with pytest.raises(ValueError, match="seed"):
        noisy.reset(-1)


def test_ground_truth_handles_boards_turned_across_a_path():
    board = np.array([[0.0, 0.0, 0.0889, 1.0, 0.1, math.radians(30.0)]])
    truth = GroundTruthPerception(board)
    heightmap = truth.heightmap(None, -1, (0.0, 0.0, 0.0))
    on = heightmap.heights > 0
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    u = c * heightmap.centres[..., 0] + s * heightmap.centres[..., 1]
    v = -s * heightmap.centres[..., 0] + c * heightmap.centres[..., 1]
    np.testing.assert_array_equal(on, (np.abs(u) <= 0.04445) & (np.abs(v) <= 0.5))
    assert truth.estimate(None, -1, (0.0, 0.0, 0.0)) == pytest.approx(0.1)


def camera_episode(**faults):
    # a 2.5 m straight line over boxes of 0.05 m from 0.7 m on: the camera sees them coming
    config = EpisodeConfig(
        path=Path("line", np.array([[0.0, 0.0], [2.5, 0.0]])),
        controller="baseline",
        terrain=TerrainConfig(kind="obstacles", obstacle_height_m=0.05, seed=2),
        perception="depth_camera",
        time_limit_s=4.0,
        seed=0,
        faults=FaultConfig(**faults),
    )
    return run_episode(config)


def test_the_depth_camera_runs_inside_a_real_episode():
    result = camera_episode()
    assert result.failure_reason in (None, "time_limit"), result.failure_reason
    replans = result.replans
    assert len(replans) >= 4
    assert all(0.0 <= r["E"] <= 0.3 for r in replans)
    assert any(r["E"] == pytest.approx(0.05, abs=0.005) for r in replans)  # it saw the boxes
    # uniform 0.05 m boxes: E = E_true = 0.05 whenever both see a box in the region
    assert sum(abs(r["E"] - r["E_true"]) <= 0.005 for r in replans) >= len(replans) - 1
    assert result.timings["perception_s"] > 0.0


def test_the_env_takes_one_camera_frame_per_second_shared_with_the_replan():
    env = PathFollowingEnv(path=Path("line", np.array([[0.0, 0.0], [3.0, 0.0]])),
                           perception="depth_camera", time_limit_s=3.0)  # fmt: skip
    try:
        env.reset(seed=1)
        for _ in range(3):
            env.step(np.zeros(len(env.action_space.nvec), dtype=np.int64))
        # frames at t = 0, 1, 2, 3 s; the replans' estimates at 0, 1 and 2 s share the
        # frame of their step (one more per replan would make 7)
        assert env.perception.frames == 4
    finally:
        env.close()


def test_depth_noise_fault_changes_what_the_camera_sees_not_the_ground_truth():
    clean, noisy = camera_episode(), camera_episode(depth_noise_m=0.01)
    assert FaultConfig(depth_noise_m=0.01).faults()[0].depth_noise_m == 0.01
    # the first replan, before the gaits differ: same pose, same ground truth, other E
    assert noisy.replans[0]["E_true"] == clean.replans[0]["E_true"]
    assert noisy.replans[0]["E"] != clean.replans[0]["E"]
    with pytest.raises(ValueError, match="depth_noise_m"):
        FaultConfig(depth_noise_m=-0.01)
    # as a wrapper: two noise sources add in quadrature into the camera built at reset
    env = PathFollowingEnv(path=Path("line", np.array([[0.0, 0.0], [3.0, 0.0]])),
                           perception="depth_camera", time_limit_s=2.0)  # fmt: skip
    wrapped = DepthNoiseWrapper(DepthNoiseWrapper(env, 0.003), 0.004)
    try:
        wrapped.reset(seed=0)
        assert env.perception.depth_noise_m == pytest.approx(0.005)
    finally:
        wrapped.close()
