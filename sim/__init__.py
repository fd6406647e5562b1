"""sim package: the hexapod world, its controllers and the path-following env.

Four sub-packages, each building only on those before it (docs/sim.md):
:mod:`sim.world` (robot, kinematics, terrain, client, paths, perception),
:mod:`sim.control` (gait, pursuit, controllers), :mod:`sim.evaluation` (metrics,
intervals, plots) and :mod:`sim.episodes` (the scene and its tick loop, the env, faults,
episodes, executors, rendering). The names a user runs episodes with are re-exported
here; everything else is in its sub-package.

Importing it registers the Gymnasium id ``gaitgraph/PathFollowing-v0`` (docs/env.md).
"""

from sim.control import (
    Controller,
    MotorSettings,
    Observation,
    Plan,
    controller_names,
    make_controller,
)
from sim.episodes import (
    ENV_ID,
    EXECUTORS,
    FAILURE_REASONS,
    EnvConfig,
    EpisodeConfig,
    EpisodeResult,
    FaultConfig,
    PathFollowingEnv,
    RewardWeights,
    RolloutConfig,
    RolloutResult,
    Runner,
    register,
    run_episode,
    run_many,
    run_rollout,
)
from sim.world import Path, RobotGeometry, SimSettings, TerrainConfig, builtin_path

__all__ = [
    "ENV_ID",
    "EXECUTORS",
    "FAILURE_REASONS",
    "Controller",
    "EnvConfig",
    "EpisodeConfig",
    "EpisodeResult",
    "FaultConfig",
    "MotorSettings",
    "Observation",
    "Path",
    "PathFollowingEnv",
    "Plan",
    "RewardWeights",
    "RobotGeometry",
    "RolloutConfig",
    "RolloutResult",
    "Runner",
    "SimSettings",
    "TerrainConfig",
    "builtin_path",
    "controller_names",
    "make_controller",
    "register",
    "run_episode",
    "run_many",
    "run_rollout",
]

register()
