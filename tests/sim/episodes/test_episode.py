from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from sim.episodes.faults import FaultConfig
from sim.episodes.rollout import EpisodeConfig, run_episode
from sim.world.paths import Path, builtin_path
from sim.world.terrain import TerrainConfig

_SPEC_KEYS = {
    "controller", "path", "terrain", "seed", "success", "failure_reason",
    "crosstrack_mean_m", "path_xy", "trajectory", "replans",
}  # fmt: skip
_SPEC_KEYS |= {"energy_J", "chassis_contact_fraction", "distance_m"}
_SPEC_KEYS |= {"time_to_goal_s", "mean_speed_mps", "cost_of_transport"}  # sim.evaluation.metrics
_REPLAN_KEYS = {
    "t", "E", "E_true", "B", "params", "T_P", "candidates", "survivors",
    "energy_J", "chassis_contact_fraction", "distance_m",
}  # fmt: skip


@pytest.mark.slow
def test_baseline_follows_path_1_on_flat_ground():
    result = run_episode(EpisodeConfig(path=builtin_path(1), controller="baseline", seed=1))
    assert result.success, result.failure_reason
    assert result.crosstrack_mean_m < 0.3
    traj = result.trajectory
    assert np.all(np.diff(traj[:, 0]) <= 0.1 + 1e-9)  # >= 10 Hz
    times = [r["t"] for r in result.replans]
    np.testing.assert_allclose(np.diff(times), 1.0)  # replans at 1 Hz
    assert len(result.crosstrack_m) == int(traj[-1, 0])  # 1 Hz samples
    assert result.contacts["chassis_contact_fraction"] == 0.0


def test_episode_record_has_exactly_the_spec_keys():
    config = EpisodeConfig(path=builtin_path(2), time_limit_s=2.0, terrain_label="flat")
    result = run_episode(config)
    record = json.loads(json.dumps(result.to_record()))
    assert set(record) == _SPEC_KEYS
    assert record["failure_reason"] == "time_limit" and record["success"] is False
    assert set(record["replans"][0]) == _REPLAN_KEYS
    assert len(record["replans"]) == 2  # t = 0 and t = 1 s
    assert record["replans"][0]["params"]["a2"] > record["replans"][0]["params"]["a1"]  # left arc


def test_a_robot_that_does_not_move_is_stuck():
    still = {"d": 2.0, "k2": 3.14159, "k3": 0.0, "k4": 3.14159, "k5": 0.0, "k6": 3.14159,
             "a1": 0.001, "a2": 0.001, "b": 0.05, "h": 0.2}  # fmt: skip
    config = EpisodeConfig(
        path=Path("line", np.array([[0.0, 0.0], [5.0, 0.0]])),
        controller="fixed",
        controller_options={"params": still},
        stuck_window_s=2.0,
        time_limit_s=10.0,
    )
    result = run_episode(config)
    assert result.failure_reason == "stuck"
    assert result.trajectory[-1, 0] < 4.0


def test_controller_failure_is_recorded_not_raised():
    unreachable = {"d": 2.0, "k2": 0.0, "k3": 0.0, "k4": 0.0, "k5": 0.0, "k6": 0.0,
                   "a1": 0.1, "a2": 0.1, "b": 0.1, "h": -0.2}  # fmt: skip
    config = EpisodeConfig(
        path=builtin_path(1),
        controller="fixed",
        controller_options={"params": unreachable},
        time_limit_s=2.0,
    )
    result = run_episode(config)
    assert result.failure_reason.startswith("controller_error")
    assert not result.success


def test_nonflat_episode_is_seeded():
    config = EpisodeConfig(
        path=builtin_path(1),
        terrain=TerrainConfig(kind="ramp_along_path"),
        seed=3,
        time_limit_s=3.0,
    )
    a, b = run_episode(config), run_episode(config)
    assert a.terrain == "nonflat" and a.obstacles > 0
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    other = run_episode(replace(config, seed=4))
    assert other.obstacles != a.obstacles or not np.array_equal(other.trajectory, a.trajectory)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"perception": "lidar"}, "perception"),
        ({"time_limit_s": 0.0}, "time_limit_s"),
        ({"trajectory_rate_hz": 5.0}, "trajectory_rate_hz"),
        ({"path": None}, "path"),
    ],
    ids=["perception", "time-limit", "rate", "path"],
)
def test_bad_episode_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        EpisodeConfig(**{"path": builtin_path(1), **kwargs})


@pytest.mark.parametrize(
    "fault", [{"control_latency_s": 0.5}, {"encoder_drift_rad_s": 0.05}], ids=["latency", "drift"]
)
def test_fault_settings_change_the_run(fault):
    base = EpisodeConfig(path=builtin_path(2), time_limit_s=3.0, seed=1)
    nominal = run_episode(base)
    faulty = run_episode(replace(base, faults=FaultConfig(**fault)))
    assert faulty.failure_reason == nominal.failure_reason == "time_limit"
    assert not np.allclose(faulty.trajectory[-1, 1:], nominal.trajectory[-1, 1:], atol=1e-4)
    assert [r["t"] for r in faulty.replans] == [r["t"] for r in nominal.replans]
