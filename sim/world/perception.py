"""Perception: the environment input E (average obstacle height, m) from a depth camera.

Pipeline (SPEC §6.3): a forward-facing depth camera on the chassis, rendered with
PyBullet's TinyRenderer (headless) -> metric depth (optionally with seeded per-pixel
noise) -> world points (the robot's own pixels dropped with the segmentation mask, and
points on steep faces dropped so only ground and obstacle tops remain) -> fused into a
world-frame 2.5D elevation map (:mod:`sim.world.elevation_map`) that remembers what it saw ->
E over a region around the robot. ``GroundTruthPerception`` computes the same E on the
same cells from the terrain's obstacle list. Choices and measured accuracy and cost:
docs/sim_perception.md.

**What E is** (the paper: "average obstacle height for obstacles within 0.5 m of the
robot", of its footprint's outline; heights above 0.3 m are walls):

* *Region*: in the robot's yaw frame (origin at the base's xy, x along the heading,
  level), the cells of the world grid whose centres lie within ``margin_m`` (0.5 m) of
  the standing footprint, the rectangle ``|x| <= footprint_half_m[0]``,
  ``|y| <= footprint_half_m[1]`` (0.55 m each: the 1.1 m x 1.1 m footprint), the
  footprint itself included: a rounded square reaching 1.05 m ahead, behind and to each
  side. Roll and pitch do not move it.
* *Cells*: the global grid of ``cell_m`` (0.025 m). A cell's height is the highest
  terrain point in it (camera: the highest point of the latest frame that hit it;
  ground truth: the highest box covering the cell's centre), relative to z = 0.
  Cells the camera has not seen are *unseen* (NaN): they are left out of E and counted
  in ``seen_fraction`` (the fraction of the region's cells that are seen).
* *Obstacle cells*: height > ``obstacle_threshold_m`` (5 mm: half the smallest training
  height). *Wall cells*: height > ``wall_height_m`` (0.3 m), together with their 8
  neighbours (so the lower part of a wall's face, binned beside it, is not an obstacle).
* *E* = mean height of the seen obstacle cells in the region that are not wall cells
  (area-weighted average obstacle height); E = 0 when there are none.

Perception protocol (what the episode loop calls): ``reset(seed)`` at the start of an
episode; ``observe(client, robot_id, pose)`` every ``frame_period_s`` of simulated time
(the ground truth needs no frames: ``frame_period_s = None``); ``estimate(client,
robot_id, pose) -> E`` at each replan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numba
import numpy as np

from sim.world.elevation_map import ElevationMap, ElevationMapConfig
from sim.world.terrain import inside_boxes

__all__ = [
    "CameraConfig",
    "DepthCameraPerception",
    "GroundTruthPerception",
    "HeightMap",
    "Perception",
    "RegionConfig",
    "e_from_heights",
    "region_cells",
]


class Perception(Protocol):
    """Anything that gives E (m) for the robot ``robot_id`` at base pose (x m, y m, yaw rad).

    The env (:mod:`sim.episodes.env`) calls ``reset(seed)`` at every episode start,
    ``observe(client, robot_id, pose)`` every ``frame_period_s`` of simulated time (None:
    never between replans) and ``estimate`` at every replan."""

    frame_period_s: float | None

    def reset(self, seed: int) -> None: ...

    def observe(self, client, robot_id: int, pose: tuple[float, float, float]) -> None: ...

    def estimate(self, client, robot_id: int, pose: tuple[float, float, float]) -> float: ...


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number, got {value!r}")


@dataclass(frozen=True)
class CameraConfig:
    """The depth camera (a RealSense-D435-like field of view at a small resolution).

    =================  ======  ====================================================
    field              unit    meaning
    =================  ======  ====================================================
    width_px           px      image width (80)
    height_px          px      image height (45, i.e. 16:9)
    vertical_fov_deg   deg     vertical field of view (58; horizontal is then 89)
    mount_xyz_m        m       optical centre in the chassis frame: at the chassis
                               front (x = 0.25) on a 0.25 m mast (z = 0.25)
    pitch_down_deg     deg     optical axis pitched down from the chassis x axis (30)
    near_m, far_m      m       clipping planes (0.05, 4.0)
    =================  ======  ====================================================
    """

    width_px: int = 80
    height_px: int = 45
    vertical_fov_deg: float = 58.0
    mount_xyz_m: tuple[float, float, float] = (0.25, 0.0, 0.25)
    pitch_down_deg: float = 30.0
    near_m: float = 0.05
    far_m: float = 4.0

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if not (isinstance(value, int) and 1 <= value <= 1024):
                raise ValueError(
                    f"CameraConfig.{name}: expected an int in [1, 1024], got {value!r}"
                )
        if not 1.0 <= self.vertical_fov_deg <= 170.0:
            raise ValueError("CameraConfig.vertical_fov_deg: expected a value in [1, 170] deg")
        if len(self.mount_xyz_m) != 3 or not all(math.isfinite(v) for v in self.mount_xyz_m):
            raise ValueError("CameraConfig.mount_xyz_m: expected 3 finite numbers (m)")
        if not -90.0 <= self.pitch_down_deg <= 90.0:
            raise ValueError("CameraConfig.pitch_down_deg: expected a value in [-90, 90] deg")
        _positive("CameraConfig.near_m", self.near_m)
        if not self.far_m > self.near_m:
            raise ValueError("CameraConfig.far_m: must be greater than near_m")

    @property
    def aspect(self) -> float:
        return self.width_px / self.height_px

    @property
    def horizontal_fov_deg(self) -> float:
        half = math.radians(self.vertical_fov_deg) / 2
        return math.degrees(2 * math.atan(self.aspect * math.tan(half)))


@dataclass(frozen=True)
class RegionConfig:
    """Where E is measured and how obstacles and walls are told apart (all m).

    ====================  =====  ==================================================
    field                 unit   meaning
    ====================  =====  ==================================================
    margin_m              m      distance from the footprint's outline: the
                                 paper's 0.5 m
    footprint_half_m      m      (x, y) half-sides of the standing footprint
                                 (0.55, 0.55): the 1.1 m x 1.1 m of SPEC §6.1
    cell_m                m      grid cell side (the elevation map's)
    obstacle_threshold_m  m      cells higher than this are obstacles
    wall_height_m         m      cells higher than this are walls (paper: 0.3)
    ====================  =====  ==================================================
    """

    margin_m: float = 0.5
    footprint_half_m: tuple[float, float] = (0.55, 0.55)
    cell_m: float = 0.025
    obstacle_threshold_m: float = 0.005
    wall_height_m: float = 0.3

    def __post_init__(self) -> None:
        for name in ("margin_m", "cell_m", "obstacle_threshold_m"):
            _positive(f"RegionConfig.{name}", getattr(self, name))
        if len(self.footprint_half_m) != 2 or not all(
            isinstance(v, (int, float)) and math.isfinite(v) and v >= 0
            for v in self.footprint_half_m
        ):
            raise ValueError("RegionConfig.footprint_half_m: expected 2 finite numbers >= 0 (m)")
        if not self.wall_height_m > self.obstacle_threshold_m:
            raise ValueError("RegionConfig.wall_height_m: must exceed obstacle_threshold_m")

    @property
    def reach_m(self) -> float:
        """Largest distance from the base to a point of the region."""
        return math.hypot(*self.footprint_half_m) + self.margin_m

    def contains_body(self, body_xy: np.ndarray) -> np.ndarray:
        """Whether yaw-frame points (..., 2) m lie in the region."""
        hx, hy = self.footprint_half_m
        dx = np.maximum(np.abs(body_xy[..., 0]) - hx, 0.0)
        dy = np.maximum(np.abs(body_xy[..., 1]) - hy, 0.0)
        return np.hypot(dx, dy) <= self.margin_m


def region_cells(
    pose: tuple[float, float, float], region: RegionConfig
) -> tuple[tuple[int, int], np.ndarray, np.ndarray]:
    """The world-grid patch around ``pose`` that holds the region.

    Returns the global index (i, j) of the patch's first cell, the cell centres
    (R, C, 2) m (world), and the region mask (R, C) bool. The patch reaches at least one
    cell beyond the region so that a wall just outside it still excludes its neighbours.
    """
    x, y, yaw = _check_pose(pose)
    c = region.cell_m
    reach = region.reach_m + c
    i = np.arange(math.floor((x - reach) / c), math.floor((x + reach) / c) + 1)
    j = np.arange(math.floor((y - reach) / c), math.floor((y + reach) / c) + 1)
    dx = (i + 0.5) * c - x
    dy = (j + 0.5) * c - y
    hx, hy = region.footprint_half_m
    mask = np.empty((len(dx), len(dy)), dtype=np.bool_)
    centres = np.empty((len(dx), len(dy), 2))
    _region_mask(
        dx, dy, math.cos(yaw), math.sin(yaw), float(hx), float(hy), region.margin_m**2, x, y,
        mask, centres,
    )  # fmt: skip
    return (int(i[0]), int(j[0])), centres, mask


@numba.njit(cache=True, nogil=True)
def _region_mask(dx, dy, cos, sin, hx, hy, margin2, x, y, mask, centres):  # pragma: no cover
    # distance from each centre to the footprint rectangle, in the yaw frame (as
    # RegionConfig.contains_body): the floating-point operations of the numpy expression
    # max(|cos dx + sin dy| - hx, 0) etc. one cell at a time, in one pass (compiled: the
    # dozen (R, C) numpy temporaries took 0.38 ms per decision in the episode loop)
    for r in range(dx.shape[0]):
        for q in range(dy.shape[0]):
            gx = abs(cos * dx[r] + sin * dy[q]) - hx
            gy = abs(-sin * dx[r] + cos * dy[q]) - hy
            gx = gx if gx > 0.0 else 0.0
            gy = gy if gy > 0.0 else 0.0
            mask[r, q] = gx * gx + gy * gy <= margin2
            centres[r, q, 0] = x + dx[r]
            centres[r, q, 1] = y + dy[q]


@numba.njit(cache=True, nogil=True)
def _raise_to_boxes(heights, a0, a1, b0, b1, top, boxes):  # pragma: no cover
    # heights[a0:a1, b0:b1] = max(heights, top) for each box k in boxes (axis-aligned)
    for k in boxes:
        for r in range(a0[k], a1[k]):
            for q in range(b0[k], b1[k]):
                if heights[r, q] < top[k]:
                    heights[r, q] = top[k]


@dataclass(frozen=True, eq=False)
class HeightMap:
    """The region's cells at one pose.

    ``heights`` (R, C) m above z = 0 (NaN = unseen) of the world-grid patch whose centres
    are ``centres`` (R, C, 2) m; ``mask`` (R, C) marks the region's cells.
    """

    heights: np.ndarray
    centres: np.ndarray
    mask: np.ndarray
    region: RegionConfig
    pose: tuple[float, float, float]

    @property
    def seen_fraction(self) -> float:
        """Fraction of the region's cells that are seen (not NaN)."""
        return float(np.mean(np.isfinite(self.heights[self.mask])))

    def e(self) -> float:
        """E (m) of this heightmap; see the module docstring."""
        return e_from_heights(self.heights, self.region, self.mask)


def e_from_heights(
    heights: np.ndarray, region: RegionConfig = RegionConfig(), mask: np.ndarray | None = None
) -> float:
    """E = mean height of seen obstacle cells that are not walls (m); 0 when there are none.

    ``heights`` (R, C) m, NaN = unseen (left out); ``mask`` (R, C) bool, the cells that
    count (None = all). Walls anywhere in ``heights`` exclude their 8 neighbours.
    """
    known = np.isfinite(heights)
    h = np.where(known, heights, 0.0)
    wall = h > region.wall_height_m
    if wall.any():
        padded = np.pad(wall, 1)
        grown = np.zeros_like(wall)
        for di in (0, 1, 2):
            for dj in (0, 1, 2):
                grown |= padded[di : di + wall.shape[0], dj : dj + wall.shape[1]]
        wall = grown
    obstacle = known & (h > region.obstacle_threshold_m) & ~wall
    if mask is not None:
        obstacle &= mask
    if not obstacle.any():
        return 0.0
    return float(np.mean(h[obstacle]))


def _yaw_frame(points_xy: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx = points_xy[..., 0] - x
    dy = points_xy[..., 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)


def _check_pose(pose) -> tuple[float, float, float]:
    if len(pose) != 3:
        raise ValueError(f"pose: expected (x, y, yaw), got {pose!r}")
    out = tuple(float(v) for v in pose)
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"pose: expected finite (x, y, yaw), got {pose!r}")
    return out  # type: ignore[return-value]


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an int >= 0, got {seed!r}")
    return int(seed)


class DepthCameraPerception:
    """E from the simulated depth camera (TinyRenderer, works in DIRECT mode) and a map.

    ``observe`` renders one depth + segmentation image from the chassis' current pose
    (the full 6-DoF pose from PyBullet, so body roll and pitch move the camera), adds
    seeded Gaussian noise of ``depth_noise_m`` (std, m) to each pixel's metric depth,
    drops the robot's own pixels, background and steep faces, and fuses the world points
    into the :class:`~sim.world.elevation_map.ElevationMap`. ``estimate`` takes a frame too
    unless the last one was taken at the same pose, then returns E of the map's region.

    ``frame_period_s`` is how often the episode loop should call ``observe`` (s).
    """

    def __init__(
        self,
        config: CameraConfig = CameraConfig(),
        region: RegionConfig = RegionConfig(),
        frame_period_s: float = 1.0,
        depth_noise_m: float = 0.0,
        seed: int = 0,
        window_m: float = 6.0,
        max_slope_deg: float = 30.0,
    ) -> None:
        if not 0.0 < max_slope_deg < 90.0:
            raise ValueError(
                f"max_slope_deg: expected a value in (0, 90) deg, got {max_slope_deg!r}"
            )
        _positive("frame_period_s", frame_period_s)
        if not (isinstance(depth_noise_m, (int, float)) and math.isfinite(depth_noise_m)):
            raise ValueError(f"depth_noise_m: expected a finite number >= 0, got {depth_noise_m!r}")
        if depth_noise_m < 0:
            raise ValueError(f"depth_noise_m: expected a finite number >= 0, got {depth_noise_m!r}")
        self.config = config
        self.region = region
        self.frame_period_s = float(frame_period_s)
        self.depth_noise_m = float(depth_noise_m)
        self.map = ElevationMap(ElevationMapConfig(cell_m=region.cell_m, window_m=window_m))
        # the window scrolls once the robot is a quarter window off its centre, so a
        # quarter window must hold the region's reach
        if window_m / 4 < region.reach_m + 2 * region.cell_m:
            raise ValueError(
                f"window_m: expected >= {4 * (region.reach_m + 2 * region.cell_m):.2f} m"
                f" (4 x the region's reach), got {window_m!r}"
            )
        self._tan_slope = math.tan(math.radians(max_slope_deg))
        # Per-pixel ray directions in the camera frame (x right, y up, z = forward = 1).
        # TinyRenderer samples pixel (column k, row r) at the pixel *corner*
        # (k, h - 1 - r) of the bottom-up raster, not at its centre: measured against
        # flat ground and straight edges (half a pixel off gives ~1 cm height error at 1 m).
        w, h = config.width_px, config.height_px
        tan_v = math.tan(math.radians(config.vertical_fov_deg) / 2)
        tan_h = tan_v * config.aspect
        u = (2.0 * np.arange(w) / w - 1.0) * tan_h
        v = (1.0 - 2.0 * (np.arange(h) + 1.0) / h) * tan_v
        self._ray_right, self._ray_up = np.meshgrid(u, v)  # (h, w) each
        pitch = math.radians(config.pitch_down_deg)
        self._forward_body = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
        self._up_body = np.array([math.sin(pitch), 0.0, math.cos(pitch)])
        self._mount = np.asarray(config.mount_xyz_m, dtype=float)
        self._projection: list[float] | None = None
        self.frames = 0
        self.last_seen_fraction = float("nan")
        self._last_pose: tuple[float, float, float] | None = None
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Start an episode: an empty map (every cell unseen) and the depth noise seeded
        (stream ``SeedSequence([seed, 5])`` of the episode's seed)."""
        self._rng = np.random.default_rng(np.random.SeedSequence([_check_seed(seed), 5]))
        self.map.reset()
        self.frames = 0
        self.last_seen_fraction = float("nan")
        self._last_pose = None

    def camera_pose(self, client, robot_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (eye (3,), forward (3,), up (3,)) of the camera on the chassis, m."""
        position, orientation = client.getBasePositionAndOrientation(robot_id)
        rot = np.asarray(client.getMatrixFromQuaternion(orientation), dtype=float).reshape(3, 3)
        eye = np.asarray(position) + rot @ self._mount
        return eye, rot @ self._forward_body, rot @ self._up_body

    def render(self, client, robot_id: int) -> tuple[np.ndarray, np.ndarray]:
        """One image: world points (h, w, 3) m and the segmentation (h, w) body ids.

        With ``depth_noise_m`` > 0 each pixel's depth has seeded Gaussian noise.

        Background pixels (nothing within ``far_m``) have id -1.
        """
        cfg = self.config
        eye, forward, up = self.camera_pose(client, robot_id)
        view = client.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), up.tolist())
        if self._projection is None:
            self._projection = client.computeProjectionMatrixFOV(
                cfg.vertical_fov_deg, cfg.aspect, cfg.near_m, cfg.far_m
            )
        _, _, _, depth_buffer, segmentation = client.getCameraImage(
            cfg.width_px,
            cfg.height_px,
            viewMatrix=view,
            projectionMatrix=self._projection,
            renderer=client.ER_TINY_RENDERER,
            shadow=0,
        )
        shape = (cfg.height_px, cfg.width_px)
        buffer = np.asarray(depth_buffer, dtype=float).reshape(shape)
        seg = np.asarray(segmentation).reshape(shape)
        near, far = cfg.near_m, cfg.far_m
        depth = far * near / (far - (far - near) * buffer)  # along the optical axis, m
        if self.depth_noise_m > 0:
            depth = depth + self._rng.normal(0.0, self.depth_noise_m, shape)
        seg = np.where(buffer < 1.0, seg & 0xFFFFFF, -1)
        right = np.cross(forward, up)
        rays = (
            forward[None, None, :]
            + self._ray_right[..., None] * right[None, None, :]
            + self._ray_up[..., None] * up[None, None, :]
        )
        return eye[None, None, :] + depth[..., None] * rays, seg

    def points(self, client, robot_id: int) -> np.ndarray:
        """(K, 3) world points on near-horizontal terrain surfaces seen by the camera, m.

        A terrain pixel is kept when, towards each of its 4 image neighbours that is also
        terrain, the height changes by at most tan(``max_slope_deg``) times the horizontal
        distance, and at least one such neighbour exists: ground and box tops are kept, box
        and wall faces dropped (a face point is lower than the top of its obstacle and would
        pull the cell height down), and so is the one-pixel rim where a top meets a face.
        """
        world, seg = self.render(client, robot_id)
        valid = (seg >= 0) & (seg != robot_id)  # terrain: not background, not the robot
        keep = valid.copy()
        has_neighbour = np.zeros_like(valid)
        for lo, hi in (
            ((slice(None, -1), slice(None)), (slice(1, None), slice(None))),  # rows
            ((slice(None), slice(None, -1)), (slice(None), slice(1, None))),  # columns
        ):
            step = world[hi] - world[lo]
            both = valid[lo] & valid[hi]
            steep = both & (
                np.abs(step[..., 2]) > self._tan_slope * np.hypot(step[..., 0], step[..., 1])
            )
            level = both & ~steep
            # An edge between pixels i and i + 1 concerns both of them.
            keep[lo] &= ~steep
            keep[hi] &= ~steep
            has_neighbour[lo] |= level
            has_neighbour[hi] |= level
        return world[keep & has_neighbour]

    def observe(self, client, robot_id: int, pose: tuple[float, float, float]) -> None:
        """Take one frame and fuse it into the map (``pose``: the base's x, y, yaw)."""
        pose = _check_pose(pose)
        self.map.integrate(self.points(client, robot_id), pose[:2])
        self.frames += 1
        self._last_pose = pose

    def heightmap(self, client, robot_id: int, pose: tuple[float, float, float]) -> HeightMap:
        """The region's cells around ``pose`` as the map holds them (no new frame)."""
        first, centres, mask = region_cells(pose, self.region)
        heights = self.map.patch(first, mask.shape)
        return HeightMap(heights, centres, mask, self.region, _check_pose(pose))

    def heights_at_points(self, xy: np.ndarray) -> np.ndarray:
        """Heights (K,) m the map holds at world points (K, 2) (their cells); NaN where
        unseen or outside the window."""
        return self.map.height_at(np.asarray(xy, dtype=float).reshape(-1, 2))

    def estimate(self, client, robot_id: int, pose: tuple[float, float, float]) -> float:
        """E (m) from the map, after a new frame unless one was just taken at ``pose``."""
        pose = _check_pose(pose)
        if pose != self._last_pose:
            self.observe(client, robot_id, pose)
        heightmap = self.heightmap(client, robot_id, pose)
        self.last_seen_fraction = heightmap.seen_fraction
        return heightmap.e()


class GroundTruthPerception:
    """E from the terrain's obstacle list, on the same cells and definition as the camera.

    ``obstacles`` (M, 6) rows [cx, cy, size_x, size_y, height, yaw] (m, rad; boxes on
    z = 0, as :class:`sim.world.terrain.Terrain` holds them; (M, 5) rows mean yaw 0); every
    cell is seen. With ``noise_std_m`` > 0, Gaussian noise (std m, seeded by
    ``reset``) is added to E and the result clipped at 0 (an ablation; the fault studies
    put noise on the camera's depth image instead).
    """

    frame_period_s: float | None = None  # needs no frames

    def __init__(
        self,
        obstacles: np.ndarray,
        noise_std_m: float = 0.0,
        seed: int = 0,
        region: RegionConfig = RegionConfig(),
    ) -> None:
        obstacles = np.asarray(obstacles, dtype=float)
        if obstacles.size == 0:
            obstacles = np.zeros((0, 6))
        if obstacles.ndim != 2 or obstacles.shape[1] not in (5, 6):
            raise ValueError(
                "obstacles: expected rows [cx, cy, size_x, size_y, height(, yaw)], "
                f"got shape {obstacles.shape}"
            )
        if obstacles.shape[1] == 5:
            obstacles = np.column_stack([obstacles, np.zeros(len(obstacles))])
        if not np.all(np.isfinite(obstacles)):
            raise ValueError(
                "obstacles: expected finite rows [cx, cy, size_x, size_y, height, yaw]"
            )
        if np.any(obstacles[:, 2:5] < 0):
            raise ValueError("obstacles: sizes and heights must be >= 0")
        if not (math.isfinite(noise_std_m) and noise_std_m >= 0):
            raise ValueError(f"noise_std_m: expected a finite number >= 0, got {noise_std_m!r}")
        self.obstacles = obstacles
        self.noise_std_m = float(noise_std_m)
        self.region = region
        self.last_seen_fraction = 1.0
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Start an episode: the noise seeded."""
        self._rng = np.random.default_rng(_check_seed(seed))

    def observe(self, client, robot_id: int, pose: tuple[float, float, float]) -> None:
        """Nothing to do: the ground truth needs no frames."""

    def heights_at_points(self, xy: np.ndarray) -> np.ndarray:
        """Terrain height (K,) m at world points (K, 2): the highest box covering each."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if not len(self.obstacles):
            return np.zeros(len(xy))
        inside = inside_boxes(xy, self.obstacles)
        return np.max(np.where(inside, self.obstacles[None, :, 4], 0.0), axis=1)

    def heightmap(self, client, robot_id: int, pose: tuple[float, float, float]) -> HeightMap:
        """The exact region cells around ``pose`` (``client`` is not used).

        A cell's height is the highest box covering its centre (boxes rasterised one by
        one onto the patch: the cells whose centres lie in the box, edges included).
        """
        pose = _check_pose(pose)
        first, centres, mask = region_cells(pose, self.region)
        c = self.region.cell_m
        heights = np.zeros(mask.shape)
        obs = self.obstacles
        if len(obs):
            rows, cols = mask.shape
            cos, sin = np.abs(np.cos(obs[:, 5])), np.abs(np.sin(obs[:, 5]))
            ex = cos * obs[:, 2] / 2 + sin * obs[:, 3] / 2  # world-axis half extents
            ey = sin * obs[:, 2] / 2 + cos * obs[:, 3] / 2
            # centre of local cell a is (first + a + 0.5) c: in range when lo <= centre <= hi
            a0 = np.ceil((obs[:, 0] - ex) / c - 0.5 - first[0] - 1e-9).astype(np.int64)
            a1 = np.floor((obs[:, 0] + ex) / c - 0.5 - first[0] + 1e-9).astype(np.int64) + 1
            b0 = np.ceil((obs[:, 1] - ey) / c - 0.5 - first[1] - 1e-9).astype(np.int64)
            b1 = np.floor((obs[:, 1] + ey) / c - 0.5 - first[1] + 1e-9).astype(np.int64) + 1
            a0, b0 = np.maximum(a0, 0), np.maximum(b0, 0)
            a1, b1 = np.minimum(a1, rows), np.minimum(b1, cols)
            hit = (a0 < a1) & (b0 < b1)
            # axis-aligned: the index range is the box (compiled); the maximum does not
            # depend on the order in which the boxes are raised
            aligned = np.flatnonzero(hit & (obs[:, 5] == 0.0))
            _raise_to_boxes(heights, a0, a1, b0, b1, obs[:, 4].copy(), aligned)
            for k in np.flatnonzero(hit & (obs[:, 5] != 0.0)):
                block = heights[a0[k] : a1[k], b0[k] : b1[k]]
                pts = centres[a0[k] : a1[k], b0[k] : b1[k]].reshape(-1, 2)
                inside = inside_boxes(pts, obs[k : k + 1]).reshape(block.shape)
                block[inside] = np.maximum(block[inside], obs[k, 4])
        return HeightMap(heights, centres, mask, self.region, pose)

    def estimate(self, client, robot_id: int, pose: tuple[float, float, float]) -> float:
        """E (m), with the configured noise."""
        e = self.heightmap(client, robot_id, pose).e()
        if self.noise_std_m > 0:
            e = max(0.0, e + float(self._rng.normal(0.0, self.noise_std_m)))
        return e
