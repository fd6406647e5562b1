"""A world-frame 2.5D elevation map in a robot-centric window, fused over camera frames.

The map is a square window of ``window_m`` side on a *world-aligned* grid of ``cell_m``
cells: cell (i, j) covers x in [i, i + 1) * cell_m, y in [j, j + 1) * cell_m (global
integer indices, so the grid never moves relative to the world and two maps, or a map
and the ground truth, sample the same cells). The window follows the robot: when the
robot's cell is more than a quarter window from the window's centre the window scrolls
by whole cells; cells that leave it are forgotten, cells that enter it are unseen.

Fusion (``integrate``): each frame's points are binned into cells; a cell hit by the
frame takes the highest point of *this frame* (replacing what it held: the robot walks
towards what it looks at, so the latest view is the nearest and the most finely
sampled); a cell the frame does not hit keeps its last value. So the ground under and
behind the body, which the forward camera cannot see, keeps what was seen when it was
ahead. A cell never hit since it entered the window is *unseen*: NaN in ``heights``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ElevationMap", "ElevationMapConfig"]


@dataclass(frozen=True)
class ElevationMapConfig:
    """Grid of the elevation map (m).

    =========  ====  ==========================================================
    field      unit  meaning
    =========  ====  ==========================================================
    cell_m     m     cell side (0.025: a quarter of the smallest box footprint)
    window_m   m     side of the robot-centric square window (6.0)
    =========  ====  ==========================================================
    """

    cell_m: float = 0.025
    window_m: float = 6.0

    def __post_init__(self) -> None:
        for name in ("cell_m", "window_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"ElevationMapConfig.{name}: expected a positive finite number, got {value!r}"
                )
        if self.window_m < 4 * self.cell_m:
            raise ValueError("ElevationMapConfig.window_m: expected at least 4 cells")

    @property
    def cells(self) -> int:
        """Cells along each side of the window."""
        return int(round(self.window_m / self.cell_m))


class ElevationMap:
    """The fused map; ``heights`` (n, n) m above z = 0, NaN = unseen.

    ``heights[a, b]`` is global cell (origin[0] + a, origin[1] + b).
    """

    def __init__(self, config: ElevationMapConfig = ElevationMapConfig()) -> None:
        self.config = config
        n = config.cells
        self.heights = np.full((n, n), np.nan)
        self.origin = (0, 0)  # global index of heights[0, 0]
        self._centred = False

    def reset(self) -> None:
        """Forget everything (every cell unseen)."""
        self.heights[:] = np.nan
        self._centred = False

    def cell_of(self, xy) -> np.ndarray:
        """Global integer cell indices (..., 2) of world points ``xy`` (..., 2) m."""
        return np.floor(np.asarray(xy, dtype=float) / self.config.cell_m).astype(np.int64)

    def follow(self, xy) -> None:
        """Scroll the window (by whole cells) so that it stays centred near ``xy`` (m)."""
        n = self.config.cells
        centre = self.cell_of(np.asarray(xy, dtype=float)[:2])
        wanted = (int(centre[0]) - n // 2, int(centre[1]) - n // 2)
        if not self._centred:
            self.origin, self._centred = wanted, True
            return
        if max(abs(wanted[0] - self.origin[0]), abs(wanted[1] - self.origin[1])) <= n // 4:
            return
        di, dj = wanted[0] - self.origin[0], wanted[1] - self.origin[1]
        moved = np.full_like(self.heights, np.nan)
        src_a, dst_a = _overlap(di, n)
        src_b, dst_b = _overlap(dj, n)
        if src_a is not None and src_b is not None:
            moved[dst_a, dst_b] = self.heights[src_a, src_b]
        self.heights, self.origin = moved, wanted

    def integrate(self, points: np.ndarray, robot_xy) -> int:
        """Fuse one frame's world points (K, 3) m; returns how many cells it hit.

        The window first follows ``robot_xy``; points outside it are dropped.
        """
        self.follow(robot_xy)
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        n = self.config.cells
        ij = self.cell_of(points[:, :2]) - np.asarray(self.origin)
        inside = np.all((ij >= 0) & (ij < n), axis=1)
        flat = ij[inside, 0] * n + ij[inside, 1]
        frame = np.full(n * n, -np.inf)
        np.maximum.at(frame, flat, points[inside, 2])
        hit = np.isfinite(frame)
        self.heights.reshape(-1)[hit] = frame[hit]
        return int(hit.sum())

    def lookup(self, cells: np.ndarray) -> np.ndarray:
        """Heights (...) m of global cells (..., 2); NaN for unseen or outside the window."""
        cells = np.asarray(cells, dtype=np.int64)
        n = self.config.cells
        local = cells - np.asarray(self.origin)
        inside = np.all((local >= 0) & (local < n), axis=-1)
        out = np.full(cells.shape[:-1], np.nan)
        out[inside] = self.heights[local[inside][:, 0], local[inside][:, 1]]
        return out

    def patch(self, first: tuple[int, int], shape: tuple[int, int]) -> np.ndarray:
        """Heights (R, C) m of global cells first + [0, R) x [0, C); NaN where unseen or
        outside the window (a copy)."""
        n = self.config.cells
        out = np.full(shape, np.nan)
        a0, b0 = first[0] - self.origin[0], first[1] - self.origin[1]
        lo_a, hi_a = max(a0, 0), min(a0 + shape[0], n)
        lo_b, hi_b = max(b0, 0), min(b0 + shape[1], n)
        if lo_a < hi_a and lo_b < hi_b:
            out[lo_a - a0 : hi_a - a0, lo_b - b0 : hi_b - b0] = self.heights[lo_a:hi_a, lo_b:hi_b]
        return out

    def height_at(self, xy) -> np.ndarray:
        """Heights (...) m at world points ``xy`` (..., 2); NaN where unseen."""
        return self.lookup(self.cell_of(xy))

    @property
    def seen_fraction(self) -> float:
        """Fraction of the window's cells seen at least once since they entered it."""
        return float(np.mean(np.isfinite(self.heights)))


def _overlap(shift: int, n: int) -> tuple[slice | None, slice | None]:
    """Source and destination slices along one axis for a window moved by ``shift`` cells."""
    if abs(shift) >= n:
        return None, None
    if shift >= 0:
        return slice(shift, n), slice(0, n - shift)
    return slice(0, n + shift), slice(-shift, n)
