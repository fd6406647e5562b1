"""The env's optional elevation-patch observation (SPEC §6.10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpg import GaitParams
from sim.episodes.env import UNSEEN_HEIGHT_M, EnvConfig, PathFollowingEnv, elevation_patch
from sim.world.paths import Path
from sim.world.perception import GroundTruthPerception
from sim.world.terrain import TerrainConfig

_LINE = Path("line", np.array([[0.0, 0.0], [6.0, 0.0]]))
_TRIPOD = GaitParams.for_gait("tripod", a1=0.125, a2=0.125, b=0.2, h=0.2)


def test_the_patch_is_the_terrain_in_the_robots_frame():
    # one 0.2 m box centred 1 m ahead and 0.5 m to the left of a robot facing +y
    truth = GroundTruthPerception(np.array([[-0.5, 1.0, 0.3, 0.3, 0.2, 0.0]]))
    offsets = np.stack(np.meshgrid([0.0, 1.0], [0.0, 0.5], indexing="ij"), axis=-1)
    patch = elevation_patch(truth, (0.0, 0.0, math.pi / 2), offsets)
    assert patch.dtype == np.float32
    assert patch.tolist() == [[0.0, 0.0], [0.0, pytest.approx(0.2)]]


def test_the_ground_truth_patch_is_in_the_space_and_shows_the_boxes():
    env = PathFollowingEnv(
        path=1,
        terrain=TerrainConfig(kind="ramp_along_path", obstacle_height_m=0.2),
        time_limit_s=2.0,
        elevation_patch_cells=16,
        elevation_patch_cell_m=0.1,
    )
    try:
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        patch = obs["elevation_patch"]
        assert patch.shape == (256,) and patch.min() >= 0.0  # the ground truth sees all
        obs, *_ = env.step(_TRIPOD)
        assert env.observation_space.contains(obs)
        assert obs["elevation_patch"].max() > 0.0  # boxes lie within 0.8 m of path 1
    finally:
        env.close()


def test_the_camera_patch_marks_what_it_has_not_seen():
    env = PathFollowingEnv(
        path=_LINE, perception="depth_camera", time_limit_s=2.0, elevation_patch_cells=12
    )
    try:
        obs, _ = env.reset(seed=0)
        patch = obs["elevation_patch"].reshape(12, 12)
        # the camera looks forward: ahead seen (flat ground, 0 m), far behind never
        assert np.all(np.abs(patch[-1, 4:8]) < 1e-3)
        assert np.all(patch[0, :] == UNSEEN_HEIGHT_M)
        assert env.observation_space.contains(obs)
    finally:
        env.close()


def test_no_patch_by_default():
    env = PathFollowingEnv(path=_LINE, time_limit_s=1.0)
    try:
        obs, _ = env.reset(seed=0)
        assert "elevation_patch" not in obs and "elevation_patch" not in env.observation_space
    finally:
        env.close()


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"elevation_patch_cells": -1}, "elevation_patch_cells"),
        ({"elevation_patch_cells": 2.5}, "elevation_patch_cells"),
        ({"elevation_patch_cells": 8, "elevation_patch_cell_m": 0.0}, "elevation_patch_cell_m"),
    ],
    ids=["negative", "not-integer", "cell-size"],
)
def test_bad_patch_settings_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        EnvConfig(path=1, **kwargs)


def test_a_perception_without_heights_is_refused_for_a_patch():
    class EOnly:
        frame_period_s = None

        def observe(self, client, robot_id, pose):
            pass

        def estimate(self, client, robot_id, pose):
            return 0.0

    env = PathFollowingEnv(
        path=_LINE, time_limit_s=1.0, elevation_patch_cells=4,
        perception_factory=lambda terrain, seed: EOnly(),
    )  # fmt: skip
    try:
        with pytest.raises(ValueError, match="elevation_patch_cells: .*heights_at_points"):
            env.reset(seed=0)
    finally:
        env.close()


def test_the_env_checkers_pass_with_a_patch():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = PathFollowingEnv(path=_LINE, time_limit_s=2.0, elevation_patch_cells=8)
    try:
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=True)
    finally:
        env.close()
