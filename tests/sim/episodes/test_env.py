"""PathFollowingEnv: the Gymnasium contract, outside clients, determinism, terminations,
bad input."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

import sim  # noqa: F401 - registers gaitgraph/PathFollowing-v0
from cpg import GaitParams
from sim.control.controllers import Plan
from sim.episodes.env import ENV_ID, EnvConfig, PathFollowingEnv
from sim.episodes.faults import ControlLatencyWrapper
from sim.episodes.rollout import EpisodeConfig, run_episode
from sim.episodes.runner import run_many
from sim.world.paths import Path

_LINE = Path("line", np.array([[0.0, 0.0], [6.0, 0.0]]))
_TRIPOD = GaitParams.for_gait("tripod", a1=0.125, a2=0.125, b=0.2, h=0.2)


def _short_env(**kw) -> PathFollowingEnv:
    return PathFollowingEnv(**{"path": 1, "terrain": "nonflat", "time_limit_s": 4.0, **kw})


def test_gymnasium_make_builds_the_env_with_its_spaces():
    env = gymnasium.make(ENV_ID, path=1, terrain="nonflat", time_limit_s=2.0)
    try:
        base = env.unwrapped
        assert isinstance(base, PathFollowingEnv)
        assert base.action_space.nvec.tolist() == [2, 6, 6, 6, 6, 6, 5, 5, 4, 4]
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        assert set(info) == {"t", "E", "E_true", "B"}
        assert base.world.terrain.obstacles.size > 0  # "nonflat" = the paper's ramp
    finally:
        env.close()


def test_gymnasium_and_sb3_env_checkers_pass():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    made = gymnasium.make(
        ENV_ID, path=1, terrain="nonflat", time_limit_s=3.0, render_mode="rgb_array"
    )
    env = made.unwrapped  # the checkers want the env itself (with make's spec)
    try:
        check_env(env)
        sb3_check_env(env, warn=True)
        frame = env.render()
        assert frame.dtype == np.uint8 and frame.shape == (240, 320, 3) and frame.std() > 0
    finally:
        env.close()


def test_sb3_ppo_collects_rollouts_and_updates_its_policy_on_the_env():
    # what an outside RL library needs of the env: SB3's PPO steps it through two
    # rollouts of 128 decisions, updates its networks from them, and predicts actions in
    # the env's space. Whether PPO improves the return is not checked here: at this
    # budget (256 decisions of 0.1 s) no return difference is distinguishable from seed
    # noise; the learner of our own graph policy is tested for learning in
    # tests/training/test_rl.py (test_ppo_learns_the_stand_in_turning_task)
    import torch
    from stable_baselines3 import PPO

    env = _short_env(time_limit_s=2.0, replan_period_s=0.1)
    try:
        model = PPO(
            "MultiInputPolicy", env, n_steps=128, batch_size=64, n_epochs=1, seed=0,
            device="cpu",
        )  # fmt: skip
        before = [p.detach().clone() for p in model.policy.parameters()]
        model.learn(total_timesteps=256)
        assert model.num_timesteps == 256  # two full rollouts of n_steps
        moved = [not torch.equal(a, b) for a, b in zip(before, model.policy.parameters())]
        assert sum(moved) >= len(moved) // 2, moved  # the update reached most tensors
        buffer = model.rollout_buffer
        assert buffer.full and np.all(np.isfinite(buffer.rewards))
        assert np.isfinite(buffer.returns).all() and buffer.rewards.std() > 0
        action, _ = model.predict(env.reset(seed=1)[0], deterministic=True)
        assert env.action_space.contains(action)
    finally:
        env.close()


def _rollout(env: PathFollowingEnv, seed: int, actions) -> tuple[list, list, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return observations, rewards, np.asarray(env.episode.rows)


def test_same_seed_same_episode_across_resets_and_fresh_envs():
    space = gymnasium.spaces.MultiDiscrete([2, 6, 6, 6, 6, 6, 5, 5, 4, 4], seed=5)
    actions = [space.sample() for _ in range(3)]
    env, fresh = _short_env(), _short_env()
    try:
        first = _rollout(env, 7, actions)
        _rollout(env, 8, actions)  # another world in between, same client
        again = _rollout(env, 7, actions)
        other = _rollout(fresh, 7, actions)
    finally:
        env.close()
        fresh.close()
    for run in (again, other):
        for a, b in zip(first[0], run[0], strict=True):
            for key in a:
                np.testing.assert_array_equal(a[key], b[key])
        assert first[1] == run[1]
        np.testing.assert_array_equal(first[2], run[2])


def test_same_seed_same_episode_in_another_process():
    config = EpisodeConfig(path=1, terrain="nonflat", seed=3, time_limit_s=3.0)
    here = run_episode(config)
    (there,) = run_many([config], executor="process", workers=1)
    np.testing.assert_array_equal(here.trajectory, there.trajectory)
    assert here.replans == there.replans


def test_success_terminates_with_the_bonus():
    env = PathFollowingEnv(
        path=Path("short", np.array([[0.0, 0.0], [0.8, 0.0]])), time_limit_s=20.0
    )
    try:
        env.reset(seed=0)
        for _ in range(20):
            _, reward, terminated, truncated, info = env.step(_TRIPOD)
            if terminated or truncated:
                break
        assert terminated and not truncated and info["failure_reason"] is None
        assert env.episode.success and reward > env.config.reward.success_bonus - 1.0
    finally:
        env.close()


def test_time_limit_truncates():
    env = PathFollowingEnv(path=_LINE, time_limit_s=2.0)
    try:
        env.reset(seed=0)
        flags = [env.step(_TRIPOD)[2:4] for _ in range(2)]
        assert flags == [(False, False), (False, True)]
        assert env.episode.failure == "time_limit"
        with pytest.raises(ValueError, match="reset"):
            env.step(_TRIPOD)
    finally:
        env.close()


def test_a_robot_standing_still_is_stuck():
    still = GaitParams.from_assignment({**_TRIPOD.as_assignment(), "a1": 0.001, "a2": 0.001})
    env = PathFollowingEnv(path=_LINE, time_limit_s=20.0, stuck_window_s=2.0)
    try:
        env.reset(seed=0)
        for _ in range(10):
            _, _, terminated, truncated, info = env.step(Plan(still))
            if terminated or truncated:
                break
        assert terminated and info["failure_reason"] == "stuck" and info["t"] < 4.0
    finally:
        env.close()


def test_a_robot_on_its_side_is_tipped_over_with_the_penalty():
    env = PathFollowingEnv(path=_LINE, time_limit_s=10.0)
    try:
        env.reset(seed=0)
        env.step(_TRIPOD)
        c, body = env.world.client, env.world.robot.body_id
        c.resetBasePositionAndOrientation(
            body, [1.0, 0.0, 0.6], c.getQuaternionFromEuler((1.5, 0, 0))
        )
        _, reward, terminated, _, info = env.step(_TRIPOD)
        assert terminated and info["failure_reason"] == "tipped_over"
        assert reward < -env.config.reward.fall_penalty + 1.0
    finally:
        env.close()


def test_a_non_finite_state_terminates():
    env = PathFollowingEnv(path=_LINE, time_limit_s=10.0)
    try:
        env.reset(seed=0)
        env.step(_TRIPOD)
        c, body = env.world.client, env.world.robot.body_id
        c.resetBasePositionAndOrientation(body, [math.nan, 0.0, 0.3], [0, 0, 0, 1])
        _, reward, terminated, _, info = env.step(_TRIPOD)
        assert terminated and info["failure_reason"] == "nan_state" and math.isfinite(reward)
    finally:
        env.close()


def test_bad_actions_name_the_action():
    env = PathFollowingEnv(path=_LINE, time_limit_s=2.0)
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="action"):
            env.step(np.array([2, 0, 0, 0, 0, 0, 0, 0, 0, 0]))  # d has 2 values
        with pytest.raises(ValueError, match="action"):
            env.step(np.zeros(9, dtype=np.int64))
        with pytest.raises(ValueError, match="action"):
            env.step([0.5] * 10)
    finally:
        env.close()


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"path": 7}, "path"),
        ({"path": "no_such_path.csv"}, "path"),
        ({"terrain": "mud"}, "terrain"),
        ({"perception": "lidar"}, "perception"),
        ({"replan_period_s": 0.0}, "replan_period_s"),
    ],
    ids=["path-number", "path-file", "terrain", "perception", "period"],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        EnvConfig(**{"path": 1, **kwargs})


def test_fault_wrapper_on_another_env_is_refused():
    other = gymnasium.make("CartPole-v1")
    try:
        with pytest.raises(ValueError, match="env: .*PathFollowingEnv"):
            ControlLatencyWrapper(other, 0.3)
    finally:
        other.close()


def test_step_info_accounts_energy_contacts_and_distance():
    env = PathFollowingEnv(path=_LINE, time_limit_s=3.0)
    try:
        env.reset(seed=0)
        env.step(_TRIPOD)
        _, _, _, _, info = env.step(_TRIPOD)
        assert info["energy_J"] > 0 and info["distance_m"] > 0.05
        assert info["chassis_contact_fraction"] == 0.0
        assert info["T_P"] is not None and info["candidates"] == 0
    finally:
        env.close()


class _CountingPerception:
    """A perception that looks every 0.1 s and remembers how often it was asked."""

    frame_period_s = 0.1

    def __init__(self, obstacles) -> None:
        from sim.world.perception import GroundTruthPerception

        self.truth = GroundTruthPerception(obstacles)
        self.seeds: list[int] = []
        self.frames: list[tuple] = []
        self.estimates = 0

    def reset(self, seed: int) -> None:
        self.seeds.append(seed)

    def observe(self, client, robot_id, pose) -> None:
        self.frames.append(pose)

    def estimate(self, client, robot_id, pose) -> float:
        self.estimates += 1
        return self.truth.estimate(client, robot_id, pose)


def test_the_loop_calls_the_perception_hooks_at_their_rates():
    made: list[_CountingPerception] = []

    def factory(terrain, seed):
        made.append(_CountingPerception(terrain.obstacles))
        return made[-1]

    env = PathFollowingEnv(path=_LINE, time_limit_s=2.0, perception_factory=factory)
    try:
        env.reset(seed=4)
        env.step(_TRIPOD)
        env.step(_TRIPOD)
    finally:
        env.close()
    (perception,) = made
    assert perception.seeds == [4]
    assert perception.estimates == 2  # t = 0 and t = 1 s: one per decision
    assert len(perception.frames) == 21  # t = 0, then every 0.1 s up to 2 s
