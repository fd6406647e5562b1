from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from sim.world.client import SimSettings, make_client
from sim.world.paths import builtin_path
from sim.world.terrain import TerrainConfig, make_terrain

_PATH = SimpleNamespace(xy=np.array([[0.0, 0.0], [4.0, 0.0], [7.0, 3.0]]))


@pytest.fixture()
def client():
    c = make_client(SimSettings())
    yield c
    c.disconnect()


def _ray_heights(client, points_xy):
    starts = np.c_[points_xy, np.full(len(points_xy), 1.0)]
    ends = np.c_[points_xy, np.full(len(points_xy), -0.1)]
    hits = client.rayTestBatch(starts.tolist(), ends.tolist())
    return np.array([h[3][2] for h in hits]), np.array([h[0] for h in hits])


@pytest.mark.parametrize(
    "config, path",
    [
        (TerrainConfig(kind="obstacles", obstacle_height_m=0.1, seed=4), None),
        (TerrainConfig(kind="ramp_along_path", obstacle_height_m=0.1, seed=5), _PATH),
    ],
    ids=["poisson-0.1m", "ramp-along-path"],
)
def test_every_obstacle_is_present_in_the_collision_world(client, config, path):
    terrain = make_terrain(config, path)
    bodies = terrain.build(client)
    obstacles = terrain.obstacles
    assert len(obstacles) > 16  # more than a compound shape would keep
    assert len(bodies) > 2  # several mesh tiles
    heights, hit_bodies = _ray_heights(client, obstacles[:, :2])
    np.testing.assert_allclose(heights, terrain.height_at(obstacles[:, :2]), atol=1e-6)
    assert set(hit_bodies.tolist()) <= set(bodies[1:])  # every centre hits an obstacle mesh
    # every corner (just inside) is present as well
    inset = obstacles[:, 2:4] / 2 - 1e-3
    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        corners = obstacles[:, :2] + inset * np.array([sx, sy])
        heights, _ = _ray_heights(client, corners)
        np.testing.assert_allclose(heights, terrain.height_at(corners), atol=1e-6)


def test_obstacles_are_collidable(client):
    terrain = make_terrain(TerrainConfig(kind="obstacles", obstacle_height_m=0.1, seed=4))
    terrain.build(client)
    obstacles = terrain.obstacles[:20]
    radius = 0.03
    shape = client.createCollisionShape(client.GEOM_SPHERE, radius=radius)
    balls = [
        client.createMultiBody(0.2, shape, basePosition=[o[0], o[1], o[4] + 0.1]) for o in obstacles
    ]
    for _ in range(240):
        client.stepSimulation()
    rest = np.array([client.getBasePositionAndOrientation(b)[0][2] for b in balls])
    tops = terrain.height_at(obstacles[:, :2]) + radius
    np.testing.assert_allclose(rest, tops, atol=0.005)  # resting on top, within 5 mm


def test_ramp_height_rises_linearly_along_the_path():
    terrain = make_terrain(TerrainConfig(kind="ramp_along_path", seed=2), _PATH)
    obstacles = terrain.obstacles
    near_start = obstacles[obstacles[:, 0] < 1.5, 4]
    near_end = obstacles[(obstacles[:, 0] > 6.0) & (obstacles[:, 1] > 2.0), 4]
    assert near_start.max() < 0.03
    assert near_end.min() > 0.08
    assert obstacles[:, 4].max() <= 0.1 + 1e-12


def test_start_is_clear_and_generation_is_seeded():
    config = TerrainConfig(kind="obstacles", obstacle_height_m=0.05, seed=11)
    a, b = make_terrain(config), make_terrain(config)
    np.testing.assert_array_equal(a.obstacles, b.obstacles)
    other = make_terrain(TerrainConfig(kind="obstacles", obstacle_height_m=0.05, seed=12))
    assert not np.array_equal(a.obstacles, other.obstacles)
    assert a.height_at(np.array([[0.0, 0.0], [0.5, 0.3], [-0.4, 0.4]])).max() == 0.0
    assert np.all(a.obstacles[:, 4] == 0.05)


def test_flat_terrain_has_no_obstacles(client):
    terrain = make_terrain(TerrainConfig())
    assert terrain.obstacles.shape == (0, 6)
    assert len(terrain.build(client)) == 1


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"kind": "hills"}, "kind"),
        ({"obstacle_height_m": -0.1}, "obstacle_height_m"),
        ({"footprint_m": (0.3, 0.1)}, "footprint_m"),
        ({"intensity_per_m2": -1.0}, "intensity_per_m2"),
        ({"board_spacing_m": (1.0, 0.5)}, "board_spacing_m"),
        ({"board_spacing_m": (0.05, 0.5)}, "board_spacing_m"),
        ({"board_width_m": 0.0, "board_spacing_m": (0.6, 1.2)}, "board_width_m"),
    ],
    ids=["kind", "height", "footprint", "intensity", "spacing", "spacing-width", "width"],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        TerrainConfig(**kwargs)


@pytest.mark.parametrize("kind", ["ramp_along_path", "boards"])
def test_path_families_need_a_path(kind):
    with pytest.raises(ValueError, match="path"):
        make_terrain(TerrainConfig(kind=kind))


@pytest.mark.parametrize("number", [1, 2, 3])
@pytest.mark.parametrize("level", [0.05, 0.25])
def test_ramp_obstacles_rise_to_the_level_along_the_path_in_the_collision_world(
    client, number, level
):
    path = builtin_path(number)
    config = TerrainConfig(kind="ramp_along_path", obstacle_height_m=level, seed=7)
    terrain = make_terrain(config, path)
    obstacles = terrain.obstacles
    assert np.all(obstacles[:, 5] == 0.0)  # axis-aligned boxes
    for row in obstacles:
        distance, arc = path.project(row[:2])
        assert distance <= config.corridor_m + 1e-9
        assert row[4] == pytest.approx(level * arc / path.length_m, abs=1e-9)
    assert obstacles[:, 4].max() == pytest.approx(level, rel=0.1)  # reaches the level
    assert obstacles[:, 4].max() <= level + 1e-12
    terrain.build(client)
    heights, _ = _ray_heights(client, obstacles[:, :2])
    np.testing.assert_allclose(heights, terrain.height_at(obstacles[:, :2]), atol=1e-6)
    assert np.all(heights >= obstacles[:, 4] - 1e-6)  # each box is there, at least as high


@pytest.mark.parametrize("number", [1, 2, 3])
@pytest.mark.parametrize("level", [0.05, 0.1143, 0.25])
def test_boards_lie_across_the_path_where_the_config_says(client, number, level):
    path = builtin_path(number)
    config = TerrainConfig(kind="boards", obstacle_height_m=level, seed=5)
    terrain = make_terrain(config, path)
    boards = terrain.obstacles
    assert len(boards) >= path.length_m / config.board_spacing_m[1] - 2
    np.testing.assert_array_equal(boards[:, 2], config.board_width_m)
    np.testing.assert_array_equal(boards[:, 3], config.board_length_m)
    np.testing.assert_array_equal(boards[:, 4], level)
    arcs = []
    for cx, cy, _, _, _, yaw in boards:
        distance, arc = path.project((cx, cy))
        assert distance < 1e-9  # centred on the path
        ahead = path.point_at(arc + 0.01) - path.point_at(arc - 0.01)
        # across the path: the board's width axis is along the tangent
        assert abs(math.sin(math.atan2(ahead[1], ahead[0]) - yaw)) < 0.05
        arcs.append(arc)
    gaps = np.diff(arcs)
    lo, hi = config.board_spacing_m
    assert np.all(gaps >= lo - 1e-9) and np.all(gaps <= hi + 1e-9)
    assert arcs[0] - config.board_width_m / 2 >= config.clear_radius_m
    terrain.build(client)
    c, s = np.cos(boards[:, 5]), np.sin(boards[:, 5])
    along, across = np.stack([c, s], axis=1), np.stack([-s, c], axis=1)
    half_w, half_l = config.board_width_m / 2, config.board_length_m / 2
    for u, v, expect_board in [
        (0.0, 0.0, True),
        (half_w - 0.003, half_l - 0.01, True),
        (-half_w + 0.003, -half_l + 0.01, True),
        (half_w + 0.005, 0.0, False),  # just past the board's edge, along the path
        (-half_w - 0.005, 0.3, False),
    ]:
        points = boards[:, :2] + u * along + v * across
        heights, _ = _ray_heights(client, points)
        np.testing.assert_allclose(heights, terrain.height_at(points), atol=1e-6)
        if expect_board:
            np.testing.assert_allclose(heights, level, atol=1e-6)
        else:  # ground, unless another board crosses there (path 3's corners)
            assert np.mean(np.abs(heights) < 1e-6) >= 0.8


def test_boards_are_seeded():
    path = builtin_path(1)
    a = make_terrain(TerrainConfig(kind="boards", obstacle_height_m=0.1, seed=1), path)
    b = make_terrain(TerrainConfig(kind="boards", obstacle_height_m=0.1, seed=1), path)
    c = make_terrain(TerrainConfig(kind="boards", obstacle_height_m=0.1, seed=2), path)
    np.testing.assert_array_equal(a.obstacles, b.obstacles)
    assert not np.array_equal(a.obstacles[:, :2], c.obstacles[:, :2])
