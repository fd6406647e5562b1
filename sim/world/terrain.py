"""Terrains: flat ground, seeded Poisson boxes, and the benchmark families (SPEC §6.2, §6.11).

Obstacles are boxes standing on z = 0, described by rows
``[cx, cy, size_x, size_y, height, yaw]`` (m, m, m, m, m, rad; ``size_x`` is along the
box's own x axis, turned by ``yaw`` from the world's; Poisson boxes have yaw 0). They
are built as **one static concave
triangle mesh** per tile of ``tile_m`` (top and four sides of each box; a BVH mesh, not
a heightfield, and not a compound shape, so neither the 16-children limit of
``createCollisionShapeArray`` nor the 127-links limit applies), on top of an infinite
ground plane.

=================  ==========================================================  =======
kind               obstacles                                                   height
=================  ==========================================================  =======
``flat``           none                                                        --
``obstacles``      Poisson process over a square of side ``extent_m`` centred  fixed
                   on the origin (the training terrain)
``ramp_along_path``Poisson process in a corridor of half-width ``corridor_m``  0 -> max
                   around a path; height rises linearly with the arc length
                   of the obstacle's closest path point, 0 at the start and
                   ``obstacle_height_m`` at the end (the evaluation terrain)
``boards``         boards ``board_width_m`` wide (along the path) and          fixed
                   ``board_length_m`` long, laid across the path (centred on
                   it, perpendicular to its tangent) with seeded gaps along
                   the arc length uniform in ``board_spacing_m`` (the paper's
                   physical experiment)
=================  ==========================================================  =======

Box centres come from a homogeneous Poisson process of ``intensity_per_m2``; each box's
side lengths are uniform in ``footprint_m``. No obstacle is placed within
``clear_radius_m`` of the start (the origin, or the path's first point) so the robot
starts on flat ground (boards: the first board's near edge is at least that far along the
path). Obstacles lower than 2 mm are dropped (they would be thinner than
the contact tolerance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TERRAIN_KINDS", "Terrain", "TerrainConfig", "inside_boxes", "make_terrain"]

TERRAIN_KINDS = ("flat", "obstacles", "ramp_along_path", "boards")
_MIN_HEIGHT_M = 0.002


@dataclass(frozen=True)
class TerrainConfig:
    """Terrain description (all lengths m).

    ==================  ================================================  ============
    field               meaning                                           default
    ==================  ================================================  ============
    kind                one of :data:`TERRAIN_KINDS`                      ``flat``
    obstacle_height_m   box height (max height for ``ramp_along_path``)   0.1
    intensity_per_m2    Poisson intensity of box centres, 1/m^2           2.0
    footprint_m         (min, max) box side length, m                     (0.10, 0.25)
    extent_m            side of the obstacle square (``obstacles``)       8.0
    corridor_m          half-width of the corridor (``ramp_along_path``)  1.5
    clear_radius_m      obstacle-free disc around the start               0.7
    seed                seed of the Poisson process (None = 0; episodes   None
                        derive it from their own seed)
    friction            lateral friction of ground and obstacles          1.0
    tile_m              side of one mesh tile                             4.0
    board_width_m       board width along the path (``boards``)           0.0889
    board_length_m      board length across the path (``boards``)         3.0
    board_spacing_m     (min, max) gap between consecutive boards'        (0.6, 1.2)
                        centres along the path (``boards``)
    ==================  ================================================  ============
    """

    kind: str = "flat"
    obstacle_height_m: float = 0.1
    intensity_per_m2: float = 2.0
    footprint_m: tuple[float, float] = (0.10, 0.25)
    extent_m: float = 8.0
    corridor_m: float = 1.5
    clear_radius_m: float = 0.7
    seed: int | None = None
    friction: float = 1.0
    tile_m: float = 4.0
    board_width_m: float = 0.0889
    board_length_m: float = 3.0
    board_spacing_m: tuple[float, float] = (0.6, 1.2)

    def __post_init__(self) -> None:
        if self.kind not in TERRAIN_KINDS:
            raise ValueError(f"TerrainConfig.kind: {self.kind!r} is not one of {TERRAIN_KINDS}")
        if not (math.isfinite(self.obstacle_height_m) and self.obstacle_height_m >= 0):
            raise ValueError("TerrainConfig.obstacle_height_m must be finite and >= 0")
        if not self.intensity_per_m2 >= 0:
            raise ValueError("TerrainConfig.intensity_per_m2 must be >= 0")
        lo, hi = self.footprint_m
        if not 0 < lo <= hi:
            raise ValueError("TerrainConfig.footprint_m must be (min, max) with 0 < min <= max")
        lo, hi = self.board_spacing_m
        if not 0 < lo <= hi:
            raise ValueError("TerrainConfig.board_spacing_m must be (min, max) with 0 < min <= max")
        if not self.board_spacing_m[0] > self.board_width_m:
            raise ValueError("TerrainConfig.board_spacing_m: min must exceed board_width_m")
        for name in ("extent_m", "corridor_m", "tile_m", "board_width_m", "board_length_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TerrainConfig.{name} must be > 0")
        if not self.friction > 0:
            raise ValueError("TerrainConfig.friction must be > 0")


def _project_points(polyline: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (M,) and arc length (M,) of each point's closest point on the polyline."""
    a = polyline[:-1]
    seg = polyline[1:] - a
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    rel = points[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("msk,sk->ms", rel, seg) / np.maximum(seg_len**2, 1e-12), 0.0, 1.0)
    closest = a[None] + t[..., None] * seg[None]
    dist = np.linalg.norm(points[:, None, :] - closest, axis=2)
    best = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    return dist[rows, best], cum[best] + t[rows, best] * seg_len[best]


def _poisson_boxes(rng, cfg: TerrainConfig, lo_xy, hi_xy) -> np.ndarray:
    area = float(np.prod(np.asarray(hi_xy) - np.asarray(lo_xy)))
    count = rng.poisson(cfg.intensity_per_m2 * area)
    centres = rng.uniform(lo_xy, hi_xy, size=(count, 2))
    sizes = rng.uniform(cfg.footprint_m[0], cfg.footprint_m[1], size=(count, 2))
    return np.concatenate([centres, sizes], axis=1)


def inside_boxes(points_xy: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """(K, M) bool: whether point k lies in box m's footprint (edges included).

    ``points_xy`` (K, 2) m; ``obstacles`` (M, 6) rows [cx, cy, sx, sy, h, yaw].
    """
    rel = points_xy[:, None, :] - obstacles[None, :, :2]
    c, s = np.cos(obstacles[:, 5]), np.sin(obstacles[:, 5])
    u = rel[..., 0] * c + rel[..., 1] * s  # along the box's own x axis
    v = -rel[..., 0] * s + rel[..., 1] * c
    # rounding of the rotation: a point on an edge of an axis-aligned box stays inside
    tol = 1e-12
    return (np.abs(u) <= obstacles[:, 2] / 2 + tol) & (np.abs(v) <= obstacles[:, 3] / 2 + tol)


@dataclass(frozen=True)
class Terrain:
    """A generated terrain: its config and the obstacle rows ``(M, 6)``
    [cx, cy, sx, sy, h, yaw]."""

    config: TerrainConfig
    obstacles: np.ndarray

    def height_at(self, xy) -> np.ndarray:
        """Terrain height (m) at points ``xy`` (..., 2): the highest box covering each point."""
        pts = np.asarray(xy, dtype=float)
        flat = pts.reshape(-1, 2)
        out = np.zeros(len(flat))
        obs = self.obstacles
        if len(obs):
            inside = inside_boxes(flat, obs)
            out = np.max(np.where(inside, obs[None, :, 4], 0.0), axis=1)
        return out.reshape(pts.shape[:-1])

    def build(self, client) -> list[int]:
        """Create the ground and obstacle bodies in ``client``; returns their body ids."""
        plane = client.createCollisionShape(client.GEOM_PLANE)
        # a thin box as the plane's visual: TinyRenderer has no default plane visual
        plane_vis = client.createVisualShape(
            client.GEOM_BOX,
            halfExtents=[50.0, 50.0, 0.005],
            visualFramePosition=[0.0, 0.0, -0.005],
            rgbaColor=[0.75, 0.75, 0.7, 1],
        )
        ground = client.createMultiBody(0, plane, plane_vis)
        client.changeDynamics(ground, -1, lateralFriction=self.config.friction)
        bodies = [ground]
        if len(self.obstacles) == 0:
            return bodies
        tile = self.config.tile_m
        keys = np.floor(self.obstacles[:, :2] / tile).astype(np.int64)
        for key in sorted({tuple(k) for k in keys.tolist()}):
            rows = self.obstacles[np.all(keys == np.asarray(key), axis=1)]
            vertices, indices = _box_mesh(rows)
            col = client.createCollisionShape(
                client.GEOM_MESH,
                vertices=vertices,
                indices=indices,
                flags=client.GEOM_FORCE_CONCAVE_TRIMESH,
            )
            vis = client.createVisualShape(
                client.GEOM_MESH, vertices=vertices, indices=indices, rgbaColor=[0.55, 0.4, 0.3, 1]
            )
            body = client.createMultiBody(0, col, vis)
            client.changeDynamics(body, -1, lateralFriction=self.config.friction)
            bodies.append(body)
        return bodies


# a box = 8 corners; 5 faces (no bottom) = 10 triangles, counter-clockwise seen from outside
_BOX_TRIANGLES = np.array(
    [
        [4, 5, 6], [4, 6, 7],  # top
        [0, 1, 5], [0, 5, 4],  # -y
        [1, 2, 6], [1, 6, 5],  # +x
        [2, 3, 7], [2, 7, 6],  # +y
        [3, 0, 4], [3, 4, 7],  # -x
    ],
    dtype=np.int64,
)  # fmt: skip


def _box_mesh(rows: np.ndarray) -> tuple[list[list[float]], list[int]]:
    cx, cy, sx, sy, h, yaw = (rows[:, i, None] for i in range(6))
    u = np.array([-0.5, 0.5, 0.5, -0.5]) * sx  # corners in the box's own frame
    v = np.array([-0.5, -0.5, 0.5, 0.5]) * sy
    c, s = np.cos(yaw), np.sin(yaw)
    xs = cx + c * u - s * v
    ys = cy + s * u + c * v
    bottom = np.stack([xs, ys, np.zeros_like(xs)], axis=2)
    top = np.stack([xs, ys, np.repeat(h, 4, axis=1)], axis=2)
    corners = np.concatenate([bottom, top], axis=1)  # (M, 8, 3)
    tri = _BOX_TRIANGLES[None] + 8 * np.arange(len(rows))[:, None, None]
    return corners.reshape(-1, 3).tolist(), tri.reshape(-1).tolist()


def _boards(rng, config: TerrainConfig, xy: np.ndarray) -> np.ndarray:
    """Board rows [cx, cy, width, length, height, yaw] across the polyline ``xy``."""
    seg = np.diff(xy, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    lo, hi = config.board_spacing_m
    arcs = []
    s = config.clear_radius_m + config.board_width_m / 2 + rng.uniform(0.0, hi - lo)
    while s <= cum[-1]:
        arcs.append(s)
        s += rng.uniform(lo, hi)
    arcs = np.asarray(arcs)
    k = np.clip(np.searchsorted(cum, arcs, side="right") - 1, 0, len(seg) - 1)
    t = (arcs - cum[k]) / seg_len[k]
    centres = xy[k] + t[:, None] * seg[k]
    yaw = np.arctan2(seg[k, 1], seg[k, 0])  # the board's own x axis along the path
    n = len(arcs)
    return np.column_stack(
        [
            centres,
            np.full(n, config.board_width_m),
            np.full(n, config.board_length_m),
            np.full(n, config.obstacle_height_m),
            yaw,
        ]
    )


def make_terrain(config: TerrainConfig, path=None) -> Terrain:
    """Generate the obstacles of ``config`` (seeded); ``path`` (with ``.xy`` (N, 2)) is
    needed for ``ramp_along_path`` and ``boards`` and sets the clear start for every kind."""
    rng = np.random.default_rng(0 if config.seed is None else config.seed)
    start = np.zeros(2)
    if path is not None:
        start = np.asarray(path.xy, dtype=float)[0]
    if config.kind == "flat" or config.obstacle_height_m < _MIN_HEIGHT_M:
        return Terrain(config, np.zeros((0, 6)))
    if config.kind in ("ramp_along_path", "boards") and path is None:
        raise ValueError(f"make_terrain: kind {config.kind!r} needs a path")
    if config.kind == "boards":
        return Terrain(config, _boards(rng, config, np.asarray(path.xy, dtype=float)))
    if config.kind == "obstacles":
        half = config.extent_m / 2
        boxes = _poisson_boxes(rng, config, start - half, start + half)
        heights = np.full(len(boxes), config.obstacle_height_m)
    else:
        xy = np.asarray(path.xy, dtype=float)
        margin = config.corridor_m + config.footprint_m[1]
        boxes = _poisson_boxes(rng, config, xy.min(axis=0) - margin, xy.max(axis=0) + margin)
        dist, arc = _project_points(xy, boxes[:, :2])
        keep = dist <= config.corridor_m
        boxes, arc = boxes[keep], arc[keep]
        length = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
        heights = config.obstacle_height_m * np.clip(arc / length, 0.0, 1.0)
    # a box is clear of the start when its nearest point is outside the clear disc
    nearest = np.clip(start, boxes[:, :2] - boxes[:, 2:4] / 2, boxes[:, :2] + boxes[:, 2:4] / 2)
    clear = np.linalg.norm(nearest - start, axis=1) > config.clear_radius_m
    keep = clear & (heights >= _MIN_HEIGHT_M)
    yaw = np.zeros(int(keep.sum()))
    obstacles = np.column_stack([boxes[keep], heights[keep], yaw])
    return Terrain(config, obstacles.reshape(-1, 6))
