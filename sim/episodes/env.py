"""``PathFollowingEnv``: the Gymnasium environment every episode runs through (SPEC §6.10).

One :meth:`~PathFollowingEnv.step` is one decision period (``replan_period_s``, 1 s):
the action sets the CPG's ten parameters (the CPG keeps its state), the physics runs for
the period (terminations checked at the record rate, 20 Hz), and the observation of the
next decision comes back. Spaces, reward, terminations and info: docs/env.md.

Action: ``MultiDiscrete`` indices into :data:`cpg.DEFAULT_DOMAINS` in the order
d, k2..k6, a1, a2, b, h. ``step`` also takes a :class:`sim.control.controllers.Plan` or a
:class:`cpg.GaitParams` directly (the built-in controllers' parameters need not lie on
the grid, and a Plan may switch the CPG formulation).

Observation (``Dict``; float32, SI units):

================  =======  ===============================================================
key               shape    meaning
================  =======  ===============================================================
E                 (1,)     perceived average obstacle height, m (faults applied)
B                 (1,)     pure-pursuit curvature, 1/m, > 0 = left
crosstrack        (1,)     signed distance to the path, m, > 0 = path on the robot's right
                           (robot left of the path)
heading_error     (1,)     base yaw minus the path's direction at the closest point, rad
progress          (1,)     pure pursuit's arc-length progress / path length, 0..1
cpg_state         (12,)    oscillators (x / a_leg, y / b) leg-major (x1, y1, ..., x6, y6),
                           dimensionless (unit circle for d = 2 on the limit cycle)
params            (10,)    indices of the running parameters, nearest value per domain
elevation_patch   (n*n,)   only with ``elevation_patch_cells = n`` > 0: the perceived terrain
                           height, m, at an n x n robot-centric grid aligned with the
                           heading, row-major (row i forward, column j left, spacing
                           ``elevation_patch_cell_m``); -1 where the perception has not seen
================  =======  ===============================================================

The ``Controller`` protocol's richer :class:`sim.control.controllers.Observation` (pose, raw CPG
state, GaitParams) is :meth:`PathFollowingEnv.controller_observation`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from sim.control.gait import MotorSettings
from sim.episodes.scene import World, derived_seed, tipped
from sim.world.client import SimSettings
from sim.world.robot import RobotGeometry
from sim.world.terrain import TerrainConfig

__all__ = [
    "ENV_ID",
    "UNSEEN_HEIGHT_M",
    "EnvConfig",
    "PathFollowingEnv",
    "RewardWeights",
    "elevation_patch",
    "register",
]

ENV_ID = "gaitgraph/PathFollowing-v0"
PERCEPTIONS = ("ground_truth", "depth_camera")
_BOUNDS = {"E": 1.0, "B": 20.0, "crosstrack": 100.0, "heading_error": math.pi, "progress": 1.0}


@dataclass(frozen=True)
class RewardWeights:
    """Reward of a step = progress (m) - crosstrack * |crosstrack| * period (m s)
    - energy * energy / (m g) (m) + success_bonus [on success] - fall_penalty [on tipping]."""

    crosstrack: float = 1.0  # w_c, 1/s
    energy: float = 0.1  # w_e on the motors' work over m g (a length, m)
    success_bonus: float = 10.0
    fall_penalty: float = 10.0


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number, got {value!r}")


def resolve_path(path: Any):
    """A :class:`sim.world.paths.Path` from a Path, a built-in number (1-3) or a CSV file name."""
    from sim.world.paths import Path, builtin_path, load_path_csv

    if isinstance(path, Path):
        return path
    if isinstance(path, (int, np.integer)) and not isinstance(path, bool):
        if path not in (1, 2, 3):
            raise ValueError(f"path: expected a built-in path 1, 2 or 3, got {path!r}")
        return builtin_path(int(path))
    if isinstance(path, str):
        import os

        if not os.path.isfile(path):
            raise ValueError(f"path: expected 1, 2, 3 or a CSV file, no such file {path!r}")
        return load_path_csv(path)
    raise ValueError(f"path: expected a sim.world.paths.Path, 1, 2, 3 or a CSV file, got {path!r}")


def resolve_terrain(terrain: Any) -> TerrainConfig:
    """A TerrainConfig from one or a label: ``flat`` or ``nonflat`` (the paper's ramp)."""
    if isinstance(terrain, TerrainConfig):
        return terrain
    if terrain == "flat":
        return TerrainConfig(kind="flat")
    if terrain == "nonflat":
        return TerrainConfig(kind="ramp_along_path")
    raise ValueError(f"terrain: expected 'flat', 'nonflat' or a TerrainConfig, got {terrain!r}")


@dataclass(frozen=True)
class EnvConfig:
    """The world and the rules of an episode (docs/env.md has the table)."""

    path: Any
    terrain: Any = "flat"
    terrain_label: str | None = None
    time_limit_s: float = 60.0
    replan_period_s: float = 1.0
    perception: str = "ground_truth"
    lookahead_m: float | None = None
    goal_tolerance_m: float = 0.3
    start_position_std_m: float = 0.02
    start_yaw_std_rad: float = 0.035
    stuck_window_s: float = 10.0
    stuck_distance_m: float = 0.1
    trajectory_rate_hz: float = 20.0
    control_period_steps: int = 1
    formulation: str = "proposed"  # the CPG of the first decision when a step gives indices
    sim: SimSettings = SimSettings()
    motor: MotorSettings = MotorSettings()
    geometry: RobotGeometry = RobotGeometry()
    cpg_config: Any = None
    reward: RewardWeights = field(default_factory=RewardWeights)
    elevation_patch_cells: int = 0
    elevation_patch_cell_m: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", resolve_path(self.path))
        if self.terrain_label is None:
            label = self.terrain if isinstance(self.terrain, str) else None
            object.__setattr__(self, "terrain_label", label)
        object.__setattr__(self, "terrain", resolve_terrain(self.terrain))
        if self.perception not in PERCEPTIONS:
            raise ValueError(f"perception: expected one of {PERCEPTIONS}, got {self.perception!r}")
        if self.lookahead_m is not None:
            _check_positive("lookahead_m", self.lookahead_m)
        for name in ("time_limit_s", "replan_period_s", "goal_tolerance_m", "stuck_window_s"):
            _check_positive(name, getattr(self, name))
        if not self.trajectory_rate_hz >= 10:
            raise ValueError("trajectory_rate_hz: expected >= 10 Hz")
        if not (isinstance(self.control_period_steps, int) and self.control_period_steps >= 1):
            raise ValueError("control_period_steps: expected an integer >= 1")
        if not (self.start_position_std_m >= 0 and self.start_yaw_std_rad >= 0):
            raise ValueError("start_position_std_m/start_yaw_std_rad: expected >= 0")
        if not self.stuck_distance_m >= 0:
            raise ValueError("stuck_distance_m: expected >= 0")
        n = self.elevation_patch_cells
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= 64:
            raise ValueError(f"elevation_patch_cells: expected an integer in [0, 64], got {n!r}")
        _check_positive("elevation_patch_cell_m", self.elevation_patch_cell_m)

    @property
    def label(self) -> str:
        if self.terrain_label is not None:
            return self.terrain_label
        return "flat" if self.terrain.kind == "flat" else "nonflat"


def _domains():
    from cpg import DEFAULT_DOMAINS, PARAM_NAMES

    return [np.asarray(DEFAULT_DOMAINS[name], dtype=float) for name in PARAM_NAMES]


#: the elevation patch's value for a cell the perception has not seen, m
UNSEEN_HEIGHT_M = -1.0
_PATCH_MAX_M = 2.0  # heights above are clipped (a wall)


def _observation_space(n_values: list[int], patch_cells: int = 0) -> spaces.Dict:
    boxes = {k: spaces.Box(-b, b, (1,), np.float32) for k, b in _BOUNDS.items()}
    boxes["E"] = spaces.Box(0.0, _BOUNDS["E"], (1,), np.float32)
    boxes["progress"] = spaces.Box(0.0, 1.0, (1,), np.float32)
    boxes["cpg_state"] = spaces.Box(-10.0, 10.0, (12,), np.float32)
    boxes["params"] = spaces.MultiDiscrete(n_values)
    if patch_cells:
        shape = (patch_cells * patch_cells,)  # flat, as stable-baselines3's policies expect
        boxes["elevation_patch"] = spaces.Box(UNSEEN_HEIGHT_M, _PATCH_MAX_M, shape, np.float32)
    return spaces.Dict(boxes)


def _patch_offsets(cells: int, cell_m: float) -> np.ndarray:
    """(n, n, 2) body-frame (forward, left) centres of the patch's cells, m."""
    axis = (np.arange(cells) - (cells - 1) / 2) * cell_m
    return np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1)


def elevation_patch(perception, pose, offsets: np.ndarray) -> np.ndarray:
    """(n, n) float32 heights, m, the perception holds at the body-frame ``offsets``
    (n, n, 2) around ``pose`` (x, y, yaw); :data:`UNSEEN_HEIGHT_M` where unseen."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    world = np.empty_like(offsets)
    world[..., 0] = x + c * offsets[..., 0] - s * offsets[..., 1]
    world[..., 1] = y + s * offsets[..., 0] + c * offsets[..., 1]
    heights = perception.heights_at_points(world.reshape(-1, 2)).reshape(offsets.shape[:2])
    heights = np.where(np.isfinite(heights), np.clip(heights, 0.0, _PATCH_MAX_M), UNSEEN_HEIGHT_M)
    return heights.astype(np.float32)


class _Episode:
    """The mutable state of one episode (replaced at every reset)."""

    def __init__(self, seed: int, xy0: np.ndarray, yaw0: float) -> None:
        self.seed = seed
        self.xy0, self.yaw0 = xy0, yaw0
        self.started = False  # the chosen gait has not started yet (first decision pending)
        self.rows: list[tuple[float, float, float, float]] = []
        self.switches: list = []
        self.failure: str | None = None
        self.success = False
        self.distance_m = 0.0
        self.context: dict = {}  # the observation of the next decision: t, pose, E, E_true, B
        self.progress_m = 0.0
        self.decisions = 0
        self.records: list[dict] = []  # every decision's record (the info of its step)
        self.frames = 0  # perception frames taken (observe), the first at t = 0 by reset
        self.timing = {"controller_s": 0.0, "perception_s": 0.0, "convergence_s": 0.0}
        self.errors: tuple | None = None  # (pose, path errors) of the last pose asked for


class PathFollowingEnv(gymnasium.Env):
    """Follow a path with the hexapod; one step = one decision (see the module doc).

    Build it from an :class:`EnvConfig` (``config=``) or from its fields as keywords
    (``PathFollowingEnv(path=1, terrain="nonflat")``, what ``gymnasium.make`` passes).
    ``perception_factory(terrain, seed)`` (optional) builds the episode's perception
    instead of ``config.perception`` (any :class:`sim.world.perception.Perception`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        config: EnvConfig | None = None,
        render_mode: str | None = None,
        perception_factory=None,
        **kw,
    ):
        if config is None:
            config = EnvConfig(**kw)
        elif kw:
            config = replace(config, **kw)
        if not isinstance(config, EnvConfig):
            raise ValueError(f"config: expected an EnvConfig, got {type(config).__name__}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.config = config
        self.render_mode = render_mode
        self.perception_factory = perception_factory
        self._domains = _domains()
        n_values = [len(d) for d in self._domains]
        self.action_space = spaces.MultiDiscrete(n_values)
        self.observation_space = _observation_space(n_values, config.elevation_patch_cells)
        self._patch_offsets = _patch_offsets(
            config.elevation_patch_cells, config.elevation_patch_cell_m
        )
        self.faults: list = []
        self.tick_hooks: list = []  # f(client, robot_id, t) at every record tick
        self.world = World(
            config.sim, config.motor, config.geometry, config.cpg_config,
            config.control_period_steps,
        )  # fmt: skip
        import pybullet  # imported (quietly) by the client above; it prints when first imported

        self._base_pose = pybullet.getBasePositionAndOrientation
        self._euler = pybullet.getEulerFromQuaternion
        dt = self.world.dt
        self._record_every = max(1, int(round(1.0 / (config.trajectory_rate_hz * dt))))
        self._replan_every = max(1, int(round(config.replan_period_s / dt)))
        self._total = int(round(config.time_limit_s / dt))
        self._stuck_rows = max(1, int(round(config.stuck_window_s * config.trajectory_rate_hz)))
        self._mass_g = config.geometry.total_mass_kg * config.sim.gravity_m_s2
        self._path_end = tuple(float(v) for v in config.path.xy[-1])
        self._ep: _Episode | None = None

    @property
    def episode(self) -> _Episode:
        """The running episode's state: ``rows`` (trajectory [t, x, y, yaw] at 20 Hz),
        ``records`` (every decision's record), ``success``, ``failure``, ``seed``, ...
        (read it; the env writes it)."""
        if self._ep is None:
            raise ValueError("episode: call reset() first")
        return self._ep

    # -- composition -------------------------------------------------------------------
    def add_fault(self, fault) -> None:
        """Install a fault's hooks (:mod:`sim.episodes.faults`); they act from the next reset on."""
        self.faults.append(fault)

    # -- reset -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Rebuild the world from ``seed`` (None: drawn from the env's generator) and return
        the first decision's (observation, info)."""
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**31 - 1))
        from sim.world.terrain import make_terrain

        cfg = self.config
        terrain_cfg = cfg.terrain
        if terrain_cfg.seed is None:
            terrain_cfg = replace(terrain_cfg, seed=derived_seed(seed, 1))
        terrain = make_terrain(terrain_cfg, cfg.path)
        self.world.torque_scale = float(np.prod([f.torque_scale for f in self.faults]))
        self.world.rebuild(terrain)
        self._make_sensors(terrain, seed)
        # repeats differ on flat ground too: a seeded start offset (physics is deterministic)
        rng = np.random.default_rng(derived_seed(seed, 3))
        xy0 = np.asarray(cfg.path.xy[0], dtype=float) + rng.normal(0.0, cfg.start_position_std_m, 2)
        yaw0 = cfg.path.start_heading() + float(rng.normal(0.0, cfg.start_yaw_std_rad))
        self._ep = _Episode(int(seed), xy0, yaw0)
        for fault in self.faults:
            fault.reset(int(seed))
        from cpg import GaitParams

        # stand with a default tripod to take the first look; the first step starts the gait
        default = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.1, h=0.2)
        self.world.start(default, cfg.formulation, xy0, yaw0)
        pose0 = (float(xy0[0]), float(xy0[1]), float(yaw0))
        if self._frame_every is not None:
            t0 = time.perf_counter()
            self.perception.observe(self.world.client, self.world.robot.body_id, pose0)
            self._ep.timing["perception_s"] += time.perf_counter() - t0
        self._observe(pose0, 0.0)
        return self._observation(), self._context_info()

    def _make_sensors(self, terrain, seed: int) -> None:
        from sim.control.pursuit import PurePursuit, PurePursuitConfig
        from sim.world import perception

        cfg = self.config
        pursuit_cfg = PurePursuitConfig()
        if cfg.lookahead_m is not None:
            pursuit_cfg = PurePursuitConfig(lookahead_m=cfg.lookahead_m)
        self.pursuit = PurePursuit(cfg.path, pursuit_cfg)
        self.truth = perception.GroundTruthPerception(terrain.obstacles)
        if self.perception_factory is not None:
            self.perception = self.perception_factory(terrain, seed)
        elif cfg.perception == "depth_camera":
            # independent per-pixel noise sources add in quadrature
            noise = math.sqrt(sum(f.depth_noise_m**2 for f in self.faults))
            self.perception = perception.DepthCameraPerception(depth_noise_m=noise)
        else:
            # the truth itself (exact, no noise): its E is E_true, computed once (_observe)
            self.perception = self.truth
        _call_if_present(self.perception, "reset", seed)
        if cfg.elevation_patch_cells and not hasattr(self.perception, "heights_at_points"):
            raise ValueError(
                "elevation_patch_cells: the perception has no heights_at_points(xy) to read "
                f"a patch from ({type(self.perception).__name__})"
            )
        period = getattr(self.perception, "frame_period_s", None)
        self._frame_every = None if period is None else max(1, int(round(period / self.world.dt)))

    # -- observation -------------------------------------------------------------------
    def _observe(self, pose: tuple[float, float, float], t: float) -> None:
        """Perceive at ``pose``: the context of the next decision."""
        ep, client, body = self._ep, self.world.client, self.world.robot.body_id
        t0 = time.perf_counter()
        e = e_raw = float(self.perception.estimate(client, body, pose))
        for fault in self.faults:
            e = float(fault.perceive(e))
        ep.timing["perception_s"] += time.perf_counter() - t0
        if self.perception is self.truth:  # the same heightmap at the same pose
            e_true = e_raw
        else:
            e_true = float(self.truth.estimate(client, body, pose))
        b = float(self.pursuit.curvature(pose))
        ep.progress_m = float(self.pursuit.progress_m)
        ep.context = {"t": t, "pose": pose, "E": e, "E_true": e_true, "B": b}

    def _path_errors(self, pose) -> tuple[float, float]:
        """(signed crosstrack m, heading error rad) of ``pose`` against the path (the
        reward and the observation of a step ask for the same pose: computed once)."""
        cached = self._ep.errors
        if cached is not None and cached[0] is pose:  # the cache holds it: never a new one
            return cached[1]
        errors = self._crosstrack_heading(pose)
        self._ep.errors = (pose, errors)
        return errors

    def _crosstrack_heading(self, pose) -> tuple[float, float]:
        path = self.config.path
        dist, s = path.project(pose[:2])
        ds = 1e-3
        a, b = path.point_at(s - ds), path.point_at(s + ds)
        tangent = math.atan2(b[1] - a[1], b[0] - a[0])
        closest = path.point_at(s)
        cross = math.cos(tangent) * (pose[1] - closest[1]) - math.sin(tangent) * (
            pose[0] - closest[0]
        )
        sign = 1.0 if cross >= 0 else -1.0
        heading = math.atan2(math.sin(pose[2] - tangent), math.cos(pose[2] - tangent))
        return sign * dist, heading

    def _param_indices(self, params) -> np.ndarray:
        values = params.to_array()
        return np.array(
            [int(np.argmin(np.abs(d - v))) for d, v in zip(self._domains, values, strict=True)],
            dtype=np.int64,
        )

    def _observation(self) -> dict:
        ctx, cpg = self._ep.context, self.world.driver.cpg
        crosstrack, heading = self._path_errors(ctx["pose"])
        p = cpg.params
        scale = np.array([[p.a1, p.b]] * 3 + [[p.a2, p.b]] * 3)
        values = {
            "E": ctx["E"], "B": ctx["B"], "crosstrack": crosstrack, "heading_error": heading,
            "progress": _progress_fraction(self._ep.progress_m, self.config.path.length_m),
        }  # fmt: skip
        obs = {
            k: np.clip(np.array([v], np.float32), *_limits(self.observation_space[k]))
            for k, v in values.items()
        }
        state = np.nan_to_num(cpg.state / scale, nan=0.0)
        obs["cpg_state"] = np.clip(state, -10.0, 10.0).astype(np.float32).reshape(12)
        obs["params"] = self._param_indices(p)
        if self.config.elevation_patch_cells:
            obs["elevation_patch"] = elevation_patch(
                self.perception, ctx["pose"], self._patch_offsets
            ).reshape(-1)
        return obs

    def controller_observation(self):
        """The :class:`sim.control.controllers.Observation` of the next decision."""
        from sim.control.controllers import Observation

        ctx, ep, cpg = self._ep.context, self._ep, self.world.driver.cpg
        state = cpg.state if ep.started else None
        params = cpg.params if ep.started else None
        return Observation(
            ctx["t"], ctx["pose"], ctx["E"], ctx["B"], state, params, cpg.formulation,
            self.world.cpg_config,
        )  # fmt: skip

    def _context_info(self) -> dict:
        ctx = self._ep.context
        return {"t": round(ctx["t"], 6), "E": ctx["E"], "E_true": ctx["E_true"], "B": ctx["B"]}

    # -- step --------------------------------------------------------------------------
    def step(self, action):
        """Run one decision period under ``action`` (indices, a Plan or GaitParams)."""
        from sim.episodes.env_step import run_decision

        if self._ep is None:
            raise ValueError("step: call reset() before step()")
        if self._ep.failure is not None or self._ep.success:
            raise ValueError("step: the episode has ended; call reset()")
        return run_decision(self, self._as_plan(action))

    def _as_plan(self, action):
        from cpg import PARAM_NAMES, GaitParams
        from sim.control.controllers import Plan

        if isinstance(action, Plan):
            if not isinstance(action.params, GaitParams):
                raise ValueError("action: a Plan's params must be a cpg.GaitParams")
            return action
        if isinstance(action, GaitParams):
            return Plan(action)
        a = np.asarray(action)
        if a.shape != (10,) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(
                f"action: expected 10 integer indices (d, k2..k6, a1, a2, b, h), got {action!r}"
            )
        if not self.action_space.contains(a.astype(self.action_space.dtype)):
            raise ValueError(
                f"action: indices outside the domains' sizes {self.action_space.nvec.tolist()}: "
                f"{a.tolist()}"
            )
        values = {n: float(d[i]) for n, d, i in zip(PARAM_NAMES, self._domains, a, strict=True)}
        return Plan(GaitParams.from_assignment(values))

    # -- the per-tick checks -----------------------------------------------------------
    def tick(self, step: int) -> str | None:
        """At a record tick: faults' joint offsets, pose, NaN/tip/success/stuck checks."""
        ep, world, cfg = self._ep, self.world, self.config
        t = step * world.dt
        if self.faults:
            offsets = [o for f in self.faults if (o := f.joint_offsets(t)) is not None]
            if offsets:
                world.driver.joint_offsets = np.sum(offsets, axis=0)
        c, body = world.client, world.robot.body_id
        # PyBullet's own functions with the client's id: BulletClient wraps every call
        position, orientation = self._base_pose(body, c._client)
        rpy = self._euler(orientation)
        x, y = position[0], position[1]
        if not all(map(math.isfinite, position + rpy)):
            return "nan_state"
        if ep.rows:
            ep.distance_m += math.hypot(x - ep.rows[-1][1], y - ep.rows[-1][2])
        ep.rows.append((t, x, y, rpy[2]))
        pose = (float(x), float(y), float(rpy[2]))
        if self._frame_every is not None and step // self._frame_every > ep.frames:
            ep.frames = step // self._frame_every
            t0 = time.perf_counter()
            self.perception.observe(c, body, pose)
            ep.timing["perception_s"] += time.perf_counter() - t0  # frames count as perception
        for hook in self.tick_hooks:
            hook(c, body, t)
        if tipped(rpy):
            return "tipped_over"
        end = self._path_end
        # sim.world.paths.reached_end
        if math.hypot(x - end[0], y - end[1]) <= cfg.goal_tolerance_m:
            return "success"
        rows, n = ep.rows, self._stuck_rows
        if len(rows) > n:
            moved = math.hypot(rows[-1][1] - rows[-1 - n][1], rows[-1][2] - rows[-1 - n][2])
            if moved < cfg.stuck_distance_m:
                return "stuck"
        return None

    # -- render / close ----------------------------------------------------------------
    def render(self):
        """(H, W, 3) uint8 frame from a camera behind the robot (TinyRenderer), or None."""
        if self.render_mode != "rgb_array" or self._ep is None:
            return None
        c, body = self.world.client, self.world.robot.body_id
        position, orientation = c.getBasePositionAndOrientation(body)
        yaw = c.getEulerFromQuaternion(orientation)[2]
        width, height = 320, 240
        view = c.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[position[0], position[1], 0.1], distance=2.5,
            yaw=math.degrees(yaw) - 90.0, pitch=-30.0, roll=0.0, upAxisIndex=2,
        )  # fmt: skip
        projection = c.computeProjectionMatrixFOV(60.0, width / height, 0.05, 30.0)
        _, _, rgba, _, _ = c.getCameraImage(
            width, height, viewMatrix=view, projectionMatrix=projection,
            renderer=c.ER_TINY_RENDERER,
        )  # fmt: skip
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def close(self) -> None:
        self.world.close()


def _progress_fraction(progress_m: float, length_m: float) -> float:
    return min(max(progress_m / length_m, 0.0), 1.0) if length_m > 0 else 0.0


def _limits(space) -> tuple[np.ndarray, np.ndarray]:
    return space.low, space.high


def _call_if_present(obj, name: str, *args):
    method = getattr(obj, name, None)
    return method(*args) if callable(method) else None


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (idempotent; ``import sim`` calls it)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="sim.episodes.env:PathFollowingEnv")
