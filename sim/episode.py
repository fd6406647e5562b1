"""Episodes (a controller follows a path) and rollouts (fixed parameters, no path).

``run_episode(EpisodeConfig) -> EpisodeResult`` and ``run_rollout(RolloutConfig) ->
RolloutResult`` each build a fresh PyBullet DIRECT client, run, and disconnect it, so a
result depends only on its config (the same seed gives the same result in any process).
Neither raises for a failure of the run itself: tipping over (roll or pitch > 60 deg),
a non-finite state, getting stuck, a PyBullet or controller error end the run with a
``failure_reason``; invalid configs raise ValueError when the config is built.

Episode loop, per physics step (``SimSettings.time_step_s``):
CPG advance -> foot targets -> IK -> position motors -> physics step -> contact counts.
At t = 0 and every ``replan_period_s``: pose -> pure pursuit (B) and perception (E) ->
``controller.plan`` -> the CPG switches parameters (keeping its state; a new formulation
builds a new CPG from the current state). The base pose is recorded at
``trajectory_rate_hz``; tipping, NaN, success and stuck are checked at the same rate.

Seeds: ``seed`` drives everything random in a run through ``numpy.random.SeedSequence``:
the terrain (unless its config names a seed) and perception noise.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from sim.client import SimSettings, make_client
from sim.gait import GaitDriver, MotorSettings
from sim.kinematics import LegKinematics
from sim.robot import RobotGeometry, load_robot
from sim.terrain import TerrainConfig, make_terrain

__all__ = [
    "EpisodeConfig",
    "EpisodeResult",
    "FAILURE_REASONS",
    "PERCEPTIONS",
    "RolloutConfig",
    "RolloutResult",
    "run_episode",
    "run_rollout",
]

PERCEPTIONS = ("ground_truth", "depth_camera")
FAILURE_REASONS = (
    "tipped_over",
    "nan_state",
    "stuck",
    "time_limit",
    "pybullet_error",
    "controller_error",
    "cpg_diverged",
)
_TIP_LIMIT_RAD = math.radians(60.0)
_SETTLE_S = 0.25  # the robot is placed and held still this long before t = 0


def _frozen_options(options: Mapping[str, Any] | tuple | None) -> tuple[tuple[str, Any], ...]:
    if options is None:
        return ()
    if isinstance(options, tuple):
        return tuple((str(k), v) for k, v in options)
    return tuple(sorted((str(k), v) for k, v in dict(options).items()))


def _derived_seed(seed: int, stream: int) -> int:
    return int(np.random.SeedSequence([int(seed), stream]).generate_state(1)[0])


@dataclass(frozen=True)
class EpisodeConfig:
    """One path-following episode.

    ====================  ==========================================  =================
    field                 meaning                                     default
    ====================  ==========================================  =================
    controller            registry name (:mod:`sim.controllers`)      ``baseline``
    controller_options    options of the controller (mapping)         none
    path                  :class:`sim.paths.Path` to follow           required
    terrain               :class:`TerrainConfig` (seed None = from    flat
                          ``seed``)
    terrain_label         name in the results (``flat``/``nonflat``)  from terrain kind
    seed                  seed of the run                             0
    time_limit_s          episode time limit                          60 s
    replan_period_s       controller period                           1 s
    perception            ``ground_truth`` or ``depth_camera``        ``ground_truth``
    perception_noise_m    std of ground-truth noise on E              0 m
    lookahead_m           pure pursuit lookahead (None = the          None
                          ``PurePursuitConfig`` default)
    goal_tolerance_m      success radius around the path's end        0.3 m
    start_position_std_m  seeded start offset (std, each of x, y)     0.02 m
    start_yaw_std_rad     seeded start heading offset (std)           0.035 rad (2 deg)
    stuck_window_s        stuck if the base moved less than           10 s
    stuck_distance_m      this far in the last stuck_window_s         0.1 m
    control_latency_s     delay from a replan's observation to the    0 s
                          switch of the CPG (fault studies)
    encoder_drift_rad_s   joint offsets growing at this rate, each    0 rad/s
                          joint with a seeded sign (fault studies)
    trajectory_rate_hz    base pose recording rate (>= 10)            20 Hz
    control_period_steps  physics steps per CPG/IK update             1
    sim, motor, geometry  :class:`SimSettings`, :class:`MotorSettings`, :class:`RobotGeometry`
    cpg_config            ``cpg.CPGConfig`` (None = its defaults)
    ====================  ==========================================  =================
    """

    path: Any
    controller: str = "baseline"
    controller_options: Any = ()
    terrain: TerrainConfig = TerrainConfig()
    terrain_label: str | None = None
    seed: int = 0
    time_limit_s: float = 60.0
    replan_period_s: float = 1.0
    perception: str = "ground_truth"
    perception_noise_m: float = 0.0
    lookahead_m: float | None = None
    goal_tolerance_m: float = 0.3
    start_position_std_m: float = 0.02
    start_yaw_std_rad: float = 0.035
    stuck_window_s: float = 10.0
    stuck_distance_m: float = 0.1
    control_latency_s: float = 0.0
    encoder_drift_rad_s: float = 0.0
    trajectory_rate_hz: float = 20.0
    control_period_steps: int = 1
    sim: SimSettings = SimSettings()
    motor: MotorSettings = MotorSettings()
    geometry: RobotGeometry = RobotGeometry()
    cpg_config: Any = None

    def __post_init__(self) -> None:
        if not (self.control_latency_s >= 0 and math.isfinite(self.control_latency_s)):
            raise ValueError("EpisodeConfig.control_latency_s must be finite and >= 0")
        if not (self.encoder_drift_rad_s >= 0 and math.isfinite(self.encoder_drift_rad_s)):
            raise ValueError("EpisodeConfig.encoder_drift_rad_s must be finite and >= 0")
        object.__setattr__(self, "controller_options", _frozen_options(self.controller_options))
        if self.path is None or not hasattr(self.path, "xy"):
            raise ValueError("EpisodeConfig.path: expected a sim.paths.Path")
        if self.perception not in PERCEPTIONS:
            raise ValueError(f"EpisodeConfig.perception: expected one of {PERCEPTIONS}")
        if self.lookahead_m is not None and not (
            math.isfinite(self.lookahead_m) and self.lookahead_m > 0
        ):
            raise ValueError("EpisodeConfig.lookahead_m must be a positive finite number")
        for name in ("time_limit_s", "replan_period_s", "goal_tolerance_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"EpisodeConfig.{name} must be a positive finite number")
        if not self.trajectory_rate_hz >= 10:
            raise ValueError("EpisodeConfig.trajectory_rate_hz must be >= 10 Hz")
        if not int(self.control_period_steps) >= 1:
            raise ValueError("EpisodeConfig.control_period_steps must be >= 1")
        if not (self.start_position_std_m >= 0 and self.start_yaw_std_rad >= 0):
            raise ValueError("EpisodeConfig.start_position_std_m/start_yaw_std_rad must be >= 0")
        if not self.perception_noise_m >= 0:
            raise ValueError("EpisodeConfig.perception_noise_m must be >= 0")

    @property
    def label(self) -> str:
        if self.terrain_label is not None:
            return self.terrain_label
        return "flat" if self.terrain.kind == "flat" else "nonflat"


@dataclass(frozen=True)
class RolloutConfig:
    """Fixed gait parameters on a terrain, no path (the training GA's unit of work).

    The robot starts at the origin facing +x; the trajectory is in that start frame.
    ``params`` is a ``cpg.GaitParams`` or a mapping of the ten parameters;
    ``terrain`` defaults to Poisson boxes of ``obstacle_height_m`` around the origin.
    """

    params: Any
    formulation: str = "proposed"
    obstacle_height_m: float = 0.0
    duration_s: float = 10.0
    seed: int = 0
    terrain: TerrainConfig | None = None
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
            kind=kind, obstacle_height_m=self.obstacle_height_m, seed=_derived_seed(self.seed, 1)
        )


@dataclass(frozen=True)
class RolloutResult:
    """trajectory (T, 4) rows [t s, x m, y m, yaw rad] in the start frame; contacts as
    :meth:`sim.gait.ContactStats.as_dict`; timings in s."""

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


@dataclass(frozen=True)
class EpisodeResult:
    """Outcome of one episode (SPEC §8's per-episode record plus contacts and timings)."""

    controller: str
    path: str
    terrain: str
    seed: int
    success: bool
    failure_reason: str | None
    trajectory: np.ndarray  # (T, 4) [t, x, y, yaw]
    crosstrack_m: np.ndarray  # (K,) 1 Hz samples
    path_xy: np.ndarray  # (N, 2)
    replans: list = field(default_factory=list)  # [{t, E, B, params, T_P}]
    contacts: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    obstacles: int = 0

    @property
    def crosstrack_mean_m(self) -> float:
        return float(np.mean(self.crosstrack_m)) if len(self.crosstrack_m) else float("nan")

    def to_record(self) -> dict:
        """The SPEC §8 ``episodes.jsonl`` object (plain JSON types)."""
        return {
            "controller": self.controller,
            "path": self.path,
            "terrain": self.terrain,
            "seed": int(self.seed),
            "success": bool(self.success),
            "failure_reason": self.failure_reason,
            "crosstrack_mean_m": self.crosstrack_mean_m,
            "path_xy": np.round(self.path_xy, 6).tolist(),
            "trajectory": np.round(self.trajectory, 5).tolist(),
            "replans": [dict(r) for r in self.replans],
        }


def _pose(client, body) -> tuple[np.ndarray, tuple[float, float, float]]:
    position, orientation = client.getBasePositionAndOrientation(body)
    return np.asarray(position), client.getEulerFromQuaternion(orientation)


def _tipped(rpy) -> bool:
    return abs(rpy[0]) > _TIP_LIMIT_RAD or abs(rpy[1]) > _TIP_LIMIT_RAD


class _Run:
    """Shared set-up of an episode and a rollout: client, terrain, robot, CPG, driver."""

    def __init__(self, sim, motor, geometry, terrain, cpg_config, control_period_steps):
        import cpg

        self.cpg_module = cpg
        self.cpg_config = cpg_config if cpg_config is not None else cpg.CPGConfig()
        self.client = make_client(sim)
        self.dt = sim.time_step_s
        self.terrain = terrain
        self.bodies = terrain.build(self.client)
        self.robot = load_robot(self.client, geometry)
        self.kinematics = LegKinematics(geometry)
        self.motor = motor
        self.control_period_steps = int(control_period_steps)
        self.driver: GaitDriver | None = None
        self._physics_steps = 0  # since start(), for control_period_steps > 1

    def start(self, params, formulation: str, xy, yaw: float) -> None:
        cpg = self.cpg_module.CPG(params, formulation, self.cpg_config)
        self.driver = GaitDriver(
            self.client,
            self.robot,
            self.kinematics,
            cpg,
            self.dt * self.control_period_steps,
            self.motor,
            terrain_bodies=tuple(self.bodies),
        )
        self.driver.place(xy, yaw)
        self.driver.hold(int(round(_SETTLE_S / self.dt)))
        self._physics_steps = 0

    def switch(self, params, formulation: str) -> None:
        driver = self.driver
        if formulation != driver.cpg.formulation:
            driver.cpg = self.cpg_module.CPG(
                params, formulation, self.cpg_config, state=driver.cpg.state
            )
        elif params != driver.cpg.params:
            driver.cpg.set_params(params)

    def advance(self, steps: int) -> None:
        """``steps`` physics steps; the CPG/IK is updated every control_period_steps."""
        driver = self.driver
        k = self.control_period_steps
        if k == 1:
            for _ in range(steps):
                driver.step()
            return
        client = self.client
        for _ in range(steps):
            if self._physics_steps % k == 0:
                driver.step()
            else:
                client.stepSimulation()
                driver.count_contacts()
            self._physics_steps += 1

    def close(self) -> None:
        try:
            self.client.disconnect()
        except Exception:  # noqa: BLE001 - a dead client is already closed
            pass


def _as_params(params):
    from cpg import GaitParams

    return params if isinstance(params, GaitParams) else GaitParams.from_assignment(dict(params))


def run_rollout(config: RolloutConfig) -> RolloutResult:
    """Run fixed parameters for ``duration_s``; never raises for a failed run."""
    wall0 = time.perf_counter()
    params = _as_params(config.params)
    terrain = make_terrain(config.terrain_config())
    run = _Run(
        config.sim, config.motor, config.geometry, terrain, config.cpg_config,
        config.control_period_steps,
    )  # fmt: skip
    rows: list[tuple[float, float, float, float]] = []
    failure: str | None = None
    try:
        run.start(params, config.formulation, (0.0, 0.0), 0.0)
        record_every = max(1, int(round(1.0 / (config.trajectory_rate_hz * run.dt))))
        total = int(round(config.duration_s / run.dt))
        position, rpy = _pose(run.client, run.robot.body_id)
        rows.append((0.0, position[0], position[1], rpy[2]))
        done = 0
        while done < total:
            chunk = min(record_every, total - done)
            run.advance(chunk)
            done += chunk
            position, rpy = _pose(run.client, run.robot.body_id)
            if not np.all(np.isfinite(position)):
                failure = "nan_state"
                break
            rows.append((done * run.dt, position[0], position[1], rpy[2]))
            if _tipped(rpy):
                failure = "tipped_over"
                break
    except run.cpg_module.CPGDivergenceError:
        failure = "cpg_diverged"
    except Exception as exc:  # noqa: BLE001 - PyBullet raises plain errors
        failure = f"pybullet_error: {type(exc).__name__}: {exc}"
    finally:
        contacts = run.driver.contacts.as_dict() if run.driver else {}
        run.close()
    trajectory = np.asarray(rows, dtype=float).reshape(-1, 4)
    wall = time.perf_counter() - wall0
    sim_s = float(trajectory[-1, 0]) if len(trajectory) else 0.0
    return RolloutResult(
        trajectory=trajectory,
        contacts=contacts,
        failure_reason=failure,
        timings={"wall_s": wall, "sim_s": sim_s, "real_time_factor": sim_s / wall if wall else 0},
    )


def _make_perception(config: EpisodeConfig, terrain):
    from sim import perception

    if config.perception == "depth_camera":
        return perception.DepthCameraPerception()
    return perception.GroundTruthPerception(
        terrain.obstacles,
        noise_std_m=config.perception_noise_m,
        seed=_derived_seed(config.seed, 2),
    )


def run_episode(
    config: EpisodeConfig,
    on_frame: Callable[[Any, int, float], None] | None = None,
    frame_rate_hz: float = 10.0,
) -> EpisodeResult:
    """Run one path-following episode; never raises for a failed run (see module doc).

    ``on_frame(client, robot_id, t)`` (optional, e.g. :mod:`sim.render`) is called at t = 0
    and then at ``frame_rate_hz`` (rounded to a multiple of the trajectory period).
    """
    from sim.controllers import Observation, Plan, make_controller
    from sim.paths import crosstrack_samples, reached_end
    from sim.pursuit import PurePursuit, PurePursuitConfig

    wall0 = time.perf_counter()
    path = config.path
    terrain_cfg = config.terrain
    if terrain_cfg.seed is None:
        terrain_cfg = replace(terrain_cfg, seed=_derived_seed(config.seed, 1))
    terrain = make_terrain(terrain_cfg, path)
    pursuit_config = PurePursuitConfig()
    if config.lookahead_m is not None:
        pursuit_config = PurePursuitConfig(lookahead_m=config.lookahead_m)
    pursuit = PurePursuit(path, pursuit_config)
    perception = _make_perception(config, terrain)
    run = _Run(
        config.sim, config.motor, config.geometry, terrain, config.cpg_config,
        config.control_period_steps,
    )  # fmt: skip
    cpg = run.cpg_module
    body = run.robot.body_id
    rows: list[tuple[float, float, float, float]] = []
    replans: list[dict] = []
    failure: str | None = "time_limit"
    success = False
    timing = {"controller_s": 0.0, "perception_s": 0.0, "convergence_s": 0.0}
    # repeats differ on flat ground too: a seeded start offset (physics is deterministic)
    start_rng = np.random.default_rng(_derived_seed(config.seed, 3))
    xy0 = np.asarray(path.xy[0], dtype=float) + start_rng.normal(
        0.0, config.start_position_std_m, 2
    )
    yaw0 = path.start_heading() + float(start_rng.normal(0.0, config.start_yaw_std_rad))

    controller = None

    def observe_and_plan(t: float, pose, cpg_state, params, formulation):
        t0 = time.perf_counter()
        e = float(perception.estimate(run.client, body, pose))
        t1 = time.perf_counter()
        b = float(pursuit.curvature(pose))
        obs = Observation(t, pose, e, b, cpg_state, params, formulation)
        decision = controller.plan(obs)
        t2 = time.perf_counter()
        timing["perception_s"] += t1 - t0
        timing["controller_s"] += t2 - t1
        if not isinstance(decision, Plan):
            decision = Plan(params=decision)
        new_formulation = decision.formulation or formulation
        t_p = decision.T_P
        if t_p is None:
            if cpg_state is None:
                t_p = 0.0  # a CPG started on its own limit cycle is stable at once
            else:
                t3 = time.perf_counter()
                t_p = float(
                    cpg.convergence_times(
                        cpg_state, [decision.params], new_formulation, run.cpg_config
                    )[0]
                )
                timing["convergence_s"] += time.perf_counter() - t3
        record = {
            "t": round(t, 6),
            "E": e,
            "B": b,
            "params": decision.params.as_assignment(),
            "T_P": t_p if math.isfinite(t_p) else None,
        }
        if "B_query" in decision.info:  # the B an inference controller asked its graph for
            record["B_query"] = float(decision.info["B_query"])
        replans.append(record)
        return decision.params, new_formulation

    try:
        try:
            # stand with a default tripod to take the first look, then start the chosen gait
            controller = make_controller(config.controller, dict(config.controller_options))
            default = cpg.GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.1, h=0.2)
            run.start(default, controller.formulation, xy0, yaw0)
            pose0 = (float(xy0[0]), float(xy0[1]), float(yaw0))
            params, formulation = observe_and_plan(0.0, pose0, None, None, controller.formulation)
        except Exception as exc:  # noqa: BLE001 - a controller's own failure ends the episode
            raise _ControllerError(exc) from exc
        run.start(params, formulation, xy0, yaw0)
        dt = run.dt
        record_every = max(1, int(round(1.0 / (config.trajectory_rate_hz * dt))))
        replan_every = max(1, int(round(config.replan_period_s / dt)))
        total = int(round(config.time_limit_s / dt))
        stuck_rows = max(1, int(round(config.stuck_window_s * config.trajectory_rate_hz)))
        frame_every = max(1, int(round(1.0 / (frame_rate_hz * dt * record_every)))) * record_every
        position, rpy = _pose(run.client, body)
        rows.append((0.0, position[0], position[1], rpy[2]))
        if on_frame is not None:
            on_frame(run.client, body, 0.0)
        latency_steps = int(round(config.control_latency_s / dt))
        pending: list[tuple[int, Any, str]] = []  # (step to apply at, params, formulation)
        drift = config.encoder_drift_rad_s * np.random.default_rng(
            _derived_seed(config.seed, 4)
        ).choice([-1.0, 1.0], size=18)
        done = 0
        while done < total:
            next_record = (done // record_every + 1) * record_every
            next_replan = (done // replan_every + 1) * replan_every
            target = min(next_record, next_replan, total, *(p[0] for p in pending[:1]))
            run.advance(target - done)
            done = target
            while pending and pending[0][0] <= done:
                _, delayed_params, delayed_formulation = pending.pop(0)
                run.switch(delayed_params, delayed_formulation)
            if done % record_every == 0 or done == total:
                if config.encoder_drift_rad_s > 0:
                    run.driver.joint_offsets = drift * (done * dt)
                position, rpy = _pose(run.client, body)
                if not (np.all(np.isfinite(position)) and np.all(np.isfinite(rpy))):
                    failure = "nan_state"
                    break
                rows.append((done * dt, position[0], position[1], rpy[2]))
                if on_frame is not None and done % frame_every == 0:
                    on_frame(run.client, body, done * dt)
                if _tipped(rpy):
                    failure = "tipped_over"
                    break
                if reached_end(path, position[:2], config.goal_tolerance_m):
                    success, failure = True, None
                    break
                if len(rows) > stuck_rows:
                    moved = math.hypot(
                        rows[-1][1] - rows[-1 - stuck_rows][1],
                        rows[-1][2] - rows[-1 - stuck_rows][2],
                    )
                    if moved < config.stuck_distance_m:
                        failure = "stuck"
                        break
            if done % replan_every == 0 and done < total:
                position, rpy = _pose(run.client, body)
                pose = (float(position[0]), float(position[1]), float(rpy[2]))
                driver = run.driver
                try:
                    params, formulation = observe_and_plan(
                        done * dt, pose, driver.cpg.state, driver.cpg.params, driver.cpg.formulation
                    )
                except Exception as exc:  # noqa: BLE001
                    raise _ControllerError(exc) from exc
                if latency_steps:
                    pending.append((done + latency_steps, params, formulation))
                else:
                    run.switch(params, formulation)
    except _ControllerError as exc:
        cause = exc.__cause__
        failure = f"controller_error: {type(cause).__name__}: {cause}"
    except cpg.CPGDivergenceError:
        failure = "cpg_diverged"
    except Exception as exc:  # noqa: BLE001 - PyBullet raises plain errors
        failure = f"pybullet_error: {type(exc).__name__}: {exc}"
    finally:
        contacts = run.driver.contacts.as_dict() if run.driver else {}
        run.close()
    trajectory = np.asarray(rows, dtype=float).reshape(-1, 4)
    if len(trajectory) == 0:
        trajectory = np.array([[0.0, xy0[0], xy0[1], yaw0]])
    crosstrack = crosstrack_samples(path, trajectory, 1.0)
    wall = time.perf_counter() - wall0
    sim_s = float(trajectory[-1, 0])
    timing.update(wall_s=wall, sim_s=sim_s, real_time_factor=sim_s / wall if wall else 0.0)
    return EpisodeResult(
        controller=config.controller,
        path=str(path.name),
        terrain=config.label,
        seed=int(config.seed),
        success=success,
        failure_reason=failure,
        trajectory=trajectory,
        crosstrack_m=np.asarray(crosstrack, dtype=float),
        path_xy=np.asarray(path.xy, dtype=float),
        replans=replans,
        contacts=contacts,
        timings=timing,
        obstacles=int(len(terrain.obstacles)),
    )


class _ControllerError(Exception):
    pass
