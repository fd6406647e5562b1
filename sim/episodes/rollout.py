"""Episodes (a controller follows a path in :class:`sim.episodes.env.PathFollowingEnv`) and
rollouts (fixed parameters, no path: the GA's unit), both through :class:`sim.episodes.scene.World`.

``run_episode(EpisodeConfig) -> EpisodeResult`` and ``run_rollout(RolloutConfig) ->
RolloutResult`` build a world, run and close it, so a result depends only on its config
(the same seed gives the same result in any process). Neither raises for a failure of
the run itself: tipping over, a non-finite state, getting stuck, a PyBullet or controller
error end the run with a ``failure_reason``; invalid configs raise ValueError when built.

An episode is the Gymnasium loop with a controller as the policy::

    controller.reset(seed); env.reset(seed=seed)
    until terminated or truncated: env.step(controller.act(env.controller_observation()))
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from sim.control.gait import MotorSettings
from sim.episodes.env import EnvConfig, PathFollowingEnv
from sim.episodes.faults import FaultConfig
from sim.episodes.scene import World, derived_seed, tipped
from sim.evaluation.metrics import episode_metrics
from sim.world.client import SimSettings
from sim.world.robot import RobotGeometry
from sim.world.terrain import TerrainConfig

__all__ = [
    "FAILURE_REASONS",
    "EpisodeConfig",
    "EpisodeResult",
    "RolloutConfig",
    "RolloutResult",
    "run_episode",
    "run_rollout",
]

FAILURE_REASONS = (
    "tipped_over",
    "nan_state",
    "stuck",
    "time_limit",
    "pybullet_error",
    "controller_error",
    "cpg_diverged",
)


def _frozen_options(options: Mapping[str, Any] | tuple | None) -> tuple[tuple[str, Any], ...]:
    if options is None:
        return ()
    if isinstance(options, tuple):
        return tuple((str(k), v) for k, v in options)
    return tuple(sorted((str(k), v) for k, v in dict(options).items()))


@dataclass(frozen=True)
class EpisodeConfig(EnvConfig):
    """One path-following episode: the env's :class:`sim.episodes.env.EnvConfig` fields plus

    ==================  ====================================================  ============
    field               meaning                                               default
    ==================  ====================================================  ============
    controller          registry name (:mod:`sim.control.controllers`)        ``baseline``
    controller_options  options of the controller (mapping)                   none
    seed                seed of the episode (env.reset(seed=...))             0
    faults              :class:`sim.episodes.faults.FaultConfig` (all off)    none
    ==================  ====================================================  ============
    """

    controller: str = "baseline"
    controller_options: Any = ()
    seed: int = 0
    faults: FaultConfig = FaultConfig()

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "controller_options", _frozen_options(self.controller_options))
        if not isinstance(self.faults, FaultConfig):
            raise ValueError("faults: expected a sim.episodes.faults.FaultConfig")

    def env_config(self) -> EnvConfig:
        """The env part of this config."""
        return EnvConfig(**{f.name: getattr(self, f.name) for f in fields(EnvConfig)})


@dataclass(frozen=True)
class EpisodeResult:
    """Outcome of one episode (SPEC §8's per-episode record plus contacts and timings)."""

    controller: str
    path: str
    terrain: str
    seed: int
    success: bool
    failure_reason: str | None
    trajectory: np.ndarray  # (T, 4) [t s, x m, y m, yaw rad]
    crosstrack_m: np.ndarray  # (K,) 1 Hz samples, m
    path_xy: np.ndarray  # (N, 2) m
    replans: list = field(default_factory=list)  # decision records (sim.episodes.env_step)
    contacts: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    obstacles: int = 0
    distance_m: float = 0.0
    mass_kg: float = field(default_factory=lambda: RobotGeometry().total_mass_kg)  # for CoT

    @property
    def crosstrack_mean_m(self) -> float:
        return float(np.mean(self.crosstrack_m)) if len(self.crosstrack_m) else float("nan")

    def to_record(self) -> dict:
        """The SPEC §8 ``episodes.jsonl`` object (plain JSON types)."""
        record = {
            "controller": self.controller,
            "path": self.path,
            "terrain": self.terrain,
            "seed": int(self.seed),
            "success": bool(self.success),
            "failure_reason": self.failure_reason,
            "crosstrack_mean_m": self.crosstrack_mean_m,
            "energy_J": float(self.contacts.get("energy_J", 0.0)),
            "chassis_contact_fraction": float(self.contacts.get("chassis_contact_fraction", 0.0)),
            "distance_m": float(self.distance_m),
            "path_xy": np.round(self.path_xy, 6).tolist(),
            "trajectory": np.round(self.trajectory, 5).tolist(),
            "replans": [dict(r) for r in self.replans],
        }
        # the derived metrics (time_to_goal_s, mean_speed_mps, cost_of_transport) of SPEC §8
        metrics = episode_metrics(record, self.mass_kg).as_dict()
        return {**record, **{k: v for k, v in metrics.items() if k not in record}}


class _ControllerError(Exception):
    pass


def _act(controller, env, timing: dict):
    t0 = time.perf_counter()
    try:
        plan = controller.act(env.controller_observation())
    except Exception as exc:  # noqa: BLE001 - a controller's own failure ends the episode
        raise _ControllerError(exc) from exc
    timing["controller_s"] += time.perf_counter() - t0
    return plan


def _frame_hook(on_frame, frame_rate_hz: float, env: PathFollowingEnv):
    every = max(1, int(round(1.0 / (frame_rate_hz * env._record_every * env.world.dt))))
    count = [0]

    def hook(client, robot_id, t):
        if count[0] % every == 0:
            on_frame(client, robot_id, t)
        count[0] += 1

    return hook


def _episode_loop(config: EpisodeConfig, env: PathFollowingEnv, controller) -> str | None:
    """Reset and step the env with the controller until it ends; the failure, if any."""
    controller.reset(int(config.seed))
    env.reset(seed=int(config.seed))
    timing = env.episode.timing
    try:
        while True:
            plan = _act(controller, env, timing)
            _, _, terminated, truncated, _ = env.step(plan)
            if terminated or truncated:
                return env.episode.failure
    except _ControllerError as exc:
        cause = exc.__cause__
        return f"controller_error: {type(cause).__name__}: {cause}"


def run_episode(
    config: EpisodeConfig,
    on_frame: Callable[[Any, int, float], None] | None = None,
    frame_rate_hz: float = 10.0,
) -> EpisodeResult:
    """Run one path-following episode; never raises for a failed run (see module doc).

    ``on_frame(client, robot_id, t)`` (optional, e.g. :mod:`sim.episodes.render`) is called at t = 0
    and then at ``frame_rate_hz`` (rounded to a multiple of the trajectory period).
    """
    from sim.control.controllers import make_controller

    wall0 = time.perf_counter()
    controller = None
    try:
        controller = make_controller(config.controller, dict(config.controller_options))
    except Exception as exc:  # noqa: BLE001
        failure = f"controller_error: {type(exc).__name__}: {exc}"
    env_config = config.env_config()
    formulation = getattr(controller, "formulation", env_config.formulation)
    env = PathFollowingEnv(env_config, formulation=formulation)
    for fault in config.faults.faults():
        env.add_fault(fault)
    if on_frame is not None:
        env.tick_hooks.append(_frame_hook(on_frame, frame_rate_hz, env))
    try:
        if controller is not None:
            failure = _episode_loop(config, env, controller)
        ep = env._ep
        contacts = env.world.driver.contacts.as_dict() if ep is not None else {}
    finally:
        env.close()
    return _episode_result(config, env, failure, contacts, wall0)


def _episode_result(config, env, failure, contacts, wall0) -> EpisodeResult:
    from sim.world.paths import crosstrack_samples

    ep, path = env._ep, config.path
    rows = ep.rows if ep is not None else []
    trajectory = np.asarray(rows, dtype=float).reshape(-1, 4)
    if len(trajectory) == 0:
        xy0, yaw0 = (ep.xy0, ep.yaw0) if ep is not None else (path.xy[0], path.start_heading())
        trajectory = np.array([[0.0, xy0[0], xy0[1], yaw0]])
    wall = time.perf_counter() - wall0
    sim_s = float(trajectory[-1, 0])
    timing = dict(ep.timing) if ep is not None else {}
    timing.update(wall_s=wall, sim_s=sim_s, real_time_factor=sim_s / wall if wall else 0.0)
    return EpisodeResult(
        controller=config.controller,
        path=str(path.name),
        terrain=config.label,
        seed=int(config.seed),
        success=bool(ep is not None and ep.success),
        failure_reason=failure,
        trajectory=trajectory,
        crosstrack_m=np.asarray(crosstrack_samples(path, trajectory, 1.0), dtype=float),
        path_xy=np.asarray(path.xy, dtype=float),
        replans=list(ep.records) if ep is not None else [],
        contacts=contacts,
        timings=timing,
        obstacles=int(len(env.world.terrain.obstacles)) if env.world.terrain else 0,
        distance_m=float(ep.distance_m) if ep is not None else 0.0,
        mass_kg=float(config.geometry.total_mass_kg),
    )


@dataclass(frozen=True)
class RolloutConfig:
    """Fixed gait parameters on a terrain, no path (the training GA's unit of work).

    The robot starts at the origin facing +x; the trajectory is in that start frame.
    ``params`` is a ``cpg.GaitParams`` or a mapping of the ten parameters;
    ``terrain`` defaults to Poisson boxes of ``obstacle_height_m`` around the origin;
    ``terrain_path`` (a ``sim.world.paths.Path`` in the start frame) is the path that a
    ``boards`` or ``ramp_along_path`` terrain is laid along (the GA's: the desired arc).
    """

    params: Any
    formulation: str = "proposed"
    obstacle_height_m: float = 0.0
    duration_s: float = 10.0
    seed: int = 0
    terrain: TerrainConfig | None = None
    terrain_path: Any = None
    trajectory_rate_hz: float = 20.0
    control_period_steps: int = 1
    sim: SimSettings = SimSettings()
    motor: MotorSettings = MotorSettings()
    geometry: RobotGeometry = RobotGeometry()
    cpg_config: Any = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError("RolloutConfig.duration_s must be a positive finite number")
        if not (math.isfinite(self.obstacle_height_m) and self.obstacle_height_m >= 0):
            raise ValueError("RolloutConfig.obstacle_height_m must be finite and >= 0")
        if not self.trajectory_rate_hz > 0:
            raise ValueError("RolloutConfig.trajectory_rate_hz must be > 0")

    def terrain_config(self) -> TerrainConfig:
        if self.terrain is not None:
            return self.terrain
        kind = "obstacles" if self.obstacle_height_m > 0 else "flat"
        return TerrainConfig(
            kind=kind, obstacle_height_m=self.obstacle_height_m, seed=derived_seed(self.seed, 1)
        )


@dataclass(frozen=True)
class RolloutResult:
    """trajectory (T, 4) rows [t s, x m, y m, yaw rad] in the start frame; contacts as
    :meth:`sim.control.gait.ContactStats.as_dict`; timings in s."""

    trajectory: np.ndarray
    contacts: dict
    failure_reason: str | None
    timings: dict

    @property
    def self_contact(self) -> bool:
        return bool(self.contacts.get("any_self_contact", False))

    @property
    def chassis_contact_fraction(self) -> float:
        return float(self.contacts.get("chassis_contact_fraction", 0.0))


def _as_params(params):
    from cpg import GaitParams

    return params if isinstance(params, GaitParams) else GaitParams.from_assignment(dict(params))


def _rollout_ticks(world: World, rows: list, config: RolloutConfig) -> str | None:
    def tick(step: int) -> str | None:
        position, rpy = world.pose()
        if not np.all(np.isfinite(position)):
            return "nan_state"
        rows.append((step * world.dt, position[0], position[1], rpy[2]))
        return "tipped_over" if tipped(rpy) else None

    record_every = max(1, int(round(1.0 / (config.trajectory_rate_hz * world.dt))))
    total = int(round(config.duration_s / world.dt))
    tick(0)
    return world.run(total, record_every, tick, final_tick=True)


def run_rollout(config: RolloutConfig) -> RolloutResult:
    """Run fixed parameters for ``duration_s``; never raises for a failed run."""
    from sim.world.terrain import make_terrain

    wall0 = time.perf_counter()
    world = World(
        config.sim, config.motor, config.geometry, config.cpg_config, config.control_period_steps
    )
    rows: list[tuple[float, float, float, float]] = []
    failure: str | None = None
    try:
        world.rebuild(make_terrain(config.terrain_config(), config.terrain_path))
        world.start(_as_params(config.params), config.formulation, (0.0, 0.0), 0.0)
        failure = _rollout_ticks(world, rows, config)
    except world.cpg_module.CPGDivergenceError:
        failure = "cpg_diverged"
    except Exception as exc:  # noqa: BLE001 - PyBullet raises plain errors
        failure = f"pybullet_error: {type(exc).__name__}: {exc}"
    finally:
        contacts = world.driver.contacts.as_dict() if world.driver else {}
        world.close()
    trajectory = np.asarray(rows, dtype=float).reshape(-1, 4)
    wall = time.perf_counter() - wall0
    sim_s = float(trajectory[-1, 0]) if len(trajectory) else 0.0
    return RolloutResult(
        trajectory=trajectory,
        contacts=contacts,
        failure_reason=failure,
        timings={"wall_s": wall, "sim_s": sim_s, "real_time_factor": sim_s / wall if wall else 0},
    )
