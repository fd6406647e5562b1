"""Paths to follow: the three built-in paths, user CSV files, crosstrack error, success rule.

A path is a polyline of waypoints in the world frame (x forward, y left, metres). The
three built-in paths (SPEC §6.5) start at the origin heading +x and are 6.2–7.0 m long,
so an episode at 0.15–0.3 m/s (21–47 s) fits a 60 s time limit:

=====  ==============================================================  ========
path   geometry                                                        length
=====  ==============================================================  ========
1      gentle S-curve (lane change): y = A (1 - cos(pi x / X)) / 2,     6.23 m
       A = 1.5 m, X = 6 m; starts and ends heading +x, |kappa| <= 0.21
2      left arc of radius 2.5 m through 90 deg, then 3 m straight      6.93 m
3      abrupt corners: 2.5 m straight, 90 deg left, 2 m, 90 deg         7.00 m
       right, 2.5 m
=====  ==============================================================  ========

Waypoints are 0.05 m apart (corners of path 3 kept exactly); the first segment is a
chord, so ``start_heading()`` is 0.005 rad (path 1) and 0.010 rad (path 2) rather than
0. ``build_builtin_path`` makes them from the formulas; the shipped
``sim/data/path{1,2,3}.csv`` are its output written by ``write_path_csv`` (a test checks
they agree).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

__all__ = [
    "BUILTIN_PATHS",
    "Path",
    "PathFileError",
    "build_builtin_path",
    "builtin_path",
    "crosstrack_samples",
    "load_path_csv",
    "reached_end",
    "write_path_csv",
]

BUILTIN_PATHS = (1, 2, 3)

# Waypoint spacing of the built-in paths, m.
_SPACING_M = 0.05
# Consecutive points closer than this count as repeated, m.
_REPEAT_TOL_M = 1e-9


class PathFileError(ValueError):
    """A path CSV file whose content is not a valid path (names the file and the line)."""


def _validate_xy(xy: np.ndarray, what: str) -> np.ndarray:
    xy = np.asarray(xy, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"{what}: waypoints must have shape (N, 2), got {xy.shape}")
    if xy.shape[0] < 2:
        raise ValueError(f"{what}: a path needs at least 2 waypoints, got {xy.shape[0]}")
    if not np.all(np.isfinite(xy)):
        raise ValueError(f"{what}: waypoints must be finite")
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    if np.any(steps <= _REPEAT_TOL_M):
        i = int(np.argmax(steps <= _REPEAT_TOL_M)) + 1
        raise ValueError(f"{what}: waypoint {i} repeats the previous one")
    return xy


@dataclass(frozen=True, eq=False)
class Path:
    """A polyline path in the world frame.

    ========  =======  =====================================================
    field     unit     meaning
    ========  =======  =====================================================
    name      --       label used in tables and plots ("1", "2", "3", a file stem)
    xy        m        (N, 2) waypoints, N >= 2, finite, no repeated consecutive points
    ========  =======  =====================================================
    """

    name: str
    xy: np.ndarray
    _cumulative_m: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        xy = _validate_xy(self.xy, f"path {self.name!r}")
        xy = xy.copy()
        xy.setflags(write=False)
        object.__setattr__(self, "xy", xy)
        steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        cumulative = np.concatenate([[0.0], np.cumsum(steps)])
        cumulative.setflags(write=False)
        object.__setattr__(self, "_cumulative_m", cumulative)

    @property
    def length_m(self) -> float:
        """Arc length of the polyline, m."""
        return float(self._cumulative_m[-1])

    @property
    def cumulative_m(self) -> np.ndarray:
        """(N,) arc length at each waypoint, m (read-only)."""
        return self._cumulative_m

    @property
    def end(self) -> np.ndarray:
        """(2,) last waypoint, m."""
        return self.xy[-1].copy()

    def start_heading(self) -> float:
        """Yaw of the first segment, rad: episodes start at ``xy[0]`` facing along it."""
        dx, dy = self.xy[1] - self.xy[0]
        return float(math.atan2(dy, dx))

    def distances(self, points_xy: np.ndarray) -> np.ndarray:
        """Distance of each point to the polyline, m. ``points_xy`` (K, 2) -> (K,)."""
        points = np.atleast_2d(np.asarray(points_xy, dtype=float))
        dist, _ = _project_points(self.xy, self._cumulative_m, points)
        return dist

    def project(self, point_xy) -> tuple[float, float]:
        """(distance to the polyline m, arc length s of the closest point m)."""
        dist, s = _project_points(self.xy, self._cumulative_m, np.asarray(point_xy, float)[None])
        return float(dist[0]), float(s[0])

    def point_at(self, s_m: float) -> np.ndarray:
        """(2,) point at arc length ``s_m`` (clamped to [0, length]), m."""
        s = min(max(float(s_m), 0.0), self.length_m)
        i = int(np.searchsorted(self._cumulative_m, s, side="right")) - 1
        i = min(max(i, 0), len(self.xy) - 2)
        seg = self._cumulative_m[i + 1] - self._cumulative_m[i]
        t = (s - self._cumulative_m[i]) / seg
        return self.xy[i] + t * (self.xy[i + 1] - self.xy[i])

    def mirrored(self) -> Path:
        """The left/right mirror image (y -> -y), for the mirror tests."""
        return Path(f"{self.name}-mirrored", self.xy * np.array([1.0, -1.0]))


def _project_points(
    xy: np.ndarray, cumulative: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closest point on the polyline for each of ``points`` (K, 2): (distances, arc lengths)."""
    a = xy[:-1]  # (S, 2)
    ab = xy[1:] - a
    seg_len2 = np.einsum("ij,ij->i", ab, ab)
    ap = points[:, None, :] - a[None, :, :]  # (K, S, 2)
    t = np.clip(np.einsum("ksj,sj->ks", ap, ab) / seg_len2, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    d2 = np.sum((points[:, None, :] - closest) ** 2, axis=-1)
    best = np.argmin(d2, axis=1)
    rows = np.arange(points.shape[0])
    dist = np.sqrt(d2[rows, best])
    s = cumulative[best] + t[rows, best] * np.sqrt(seg_len2[best])
    return dist, s


# ---------------------------------------------------------------------------------------
# Built-in paths


def _densify(corners: np.ndarray, spacing_m: float) -> np.ndarray:
    """Polyline through ``corners`` with points at most ``spacing_m`` apart, corners kept."""
    pieces = []
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        n = max(1, math.ceil(np.linalg.norm(b - a) / spacing_m - 1e-9))
        t = np.arange(n)[:, None] / n
        pieces.append(a + t * (b - a))
    pieces.append(corners[-1:])
    return np.concatenate(pieces)


def _s_curve(spacing_m: float) -> np.ndarray:
    amplitude_m, extent_m = 1.5, 6.0
    # Evaluate finely, then resample at equal arc length.
    x = np.linspace(0.0, extent_m, 20001)
    y = amplitude_m * (1.0 - np.cos(np.pi * x / extent_m)) / 2.0
    fine = np.stack([x, y], axis=1)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(fine, axis=0), axis=1))])
    n = math.ceil(s[-1] / spacing_m)
    s_new = np.linspace(0.0, s[-1], n + 1)
    return np.stack([np.interp(s_new, s, x), np.interp(s_new, s, y)], axis=1)


def _arc_then_straight(spacing_m: float) -> np.ndarray:
    radius_m, sweep_rad, straight_m = 2.5, math.pi / 2.0, 3.0
    n_arc = math.ceil(radius_m * sweep_rad / spacing_m)
    theta = np.linspace(0.0, sweep_rad, n_arc + 1)
    # Left turn: centre at (0, R); heading +x at the origin.
    arc = np.stack([radius_m * np.sin(theta), radius_m * (1.0 - np.cos(theta))], axis=1)
    heading = np.array([math.cos(sweep_rad), math.sin(sweep_rad)])
    end = arc[-1] + straight_m * heading
    straight = _densify(np.stack([arc[-1], end]), spacing_m)[1:]
    return np.concatenate([arc, straight])


def _corners(spacing_m: float) -> np.ndarray:
    corners = np.array([[0.0, 0.0], [2.5, 0.0], [2.5, 2.0], [5.0, 2.0]])
    return _densify(corners, spacing_m)


_BUILDERS = {1: _s_curve, 2: _arc_then_straight, 3: _corners}


def _check_number(number: int) -> int:
    if number not in BUILTIN_PATHS:
        raise ValueError(f"path number: expected one of {BUILTIN_PATHS}, got {number!r}")
    return int(number)


def build_builtin_path(number: int, spacing_m: float = _SPACING_M) -> Path:
    """Built-in path ``number`` (1, 2, 3) computed from its formula; see the module table."""
    number = _check_number(number)
    xy = _BUILDERS[number](spacing_m)
    # Exact zeros at the start keep the CSVs clean (and the heading exactly +x).
    xy[np.abs(xy) < 1e-12] = 0.0
    return Path(str(number), xy)


def builtin_path(number: int) -> Path:
    """Built-in path ``number`` (1, 2, 3) read from the shipped ``sim/data/path<n>.csv``."""
    number = _check_number(number)
    ref = resources.files("sim") / "data" / f"path{number}.csv"
    with resources.as_file(ref) as file:
        path = load_path_csv(file)
    return Path(str(number), path.xy)


# ---------------------------------------------------------------------------------------
# CSV files


def load_path_csv(file: str | os.PathLike) -> Path:
    """Read a path CSV: header ``x,y``, then one ``x,y`` row per waypoint (m).

    Blank lines are skipped. Raises ``PathFileError`` (a ``ValueError``) naming the file and
    the line for a wrong header, a row that is not two finite numbers, a point that repeats
    the previous one, or fewer than 2 points; ``FileNotFoundError`` for a missing file.
    """
    name = os.fspath(file)
    with open(name, encoding="utf-8-sig") as handle:
        lines = handle.read().splitlines()
    header_line = next((i for i, line in enumerate(lines) if line.strip()), None)
    if header_line is None:
        raise PathFileError(f"path file {name!r}: empty, expected a header line 'x,y'")
    header = [cell.strip().lower() for cell in lines[header_line].split(",")]
    if header != ["x", "y"]:
        raise PathFileError(
            f"path file {name!r}, line {header_line + 1}: expected the header 'x,y', "
            f"got {lines[header_line].strip()!r}"
        )
    points: list[tuple[float, float]] = []
    for index in range(header_line + 1, len(lines)):
        text = lines[index].strip()
        if not text:
            continue
        where = f"path file {name!r}, line {index + 1}"
        cells = text.split(",")
        if len(cells) != 2:
            raise PathFileError(f"{where}: expected two numbers 'x,y', got {text!r}")
        try:
            x, y = float(cells[0]), float(cells[1])
        except ValueError:
            raise PathFileError(f"{where}: expected two numbers 'x,y', got {text!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise PathFileError(f"{where}: coordinates must be finite, got {text!r}")
        if points and math.hypot(x - points[-1][0], y - points[-1][1]) <= _REPEAT_TOL_M:
            raise PathFileError(f"{where}: point ({x}, {y}) repeats the previous point")
        points.append((x, y))
    if len(points) < 2:
        raise PathFileError(
            f"path file {name!r}: a path needs at least 2 points, got {len(points)}"
        )
    stem = os.path.splitext(os.path.basename(name))[0]
    return Path(stem, np.array(points))


def write_path_csv(path: Path, file: str | os.PathLike) -> None:
    """Write ``path`` as a CSV with header ``x,y`` (6 decimals, i.e. micrometres)."""
    with open(os.fspath(file), "w", encoding="utf-8", newline="\n") as handle:
        handle.write("x,y\n")
        for x, y in path.xy:
            handle.write(f"{x:.6f},{y:.6f}\n")


# ---------------------------------------------------------------------------------------
# Metrics


def crosstrack_samples(path: Path, trajectory: np.ndarray, rate_hz: float = 1.0) -> np.ndarray:
    """Crosstrack error (distance from the base to the path polyline, m) sampled at ``rate_hz``.

    ``trajectory`` is (T, 4) rows ``[t, x, y, yaw]`` with non-decreasing t (s). Samples are
    taken at t0 + k / rate_hz for k = 1..K (the pose at t0 is the path start by construction,
    so it is not counted), linearly interpolating the base position between rows. A
    trajectory shorter than one period gives one sample, at its last row, so the mean is
    always defined.
    """
    traj = np.asarray(trajectory, dtype=float)
    if traj.ndim != 2 or traj.shape[1] != 4 or traj.shape[0] < 1:
        raise ValueError(f"trajectory: expected shape (T, 4) rows [t, x, y, yaw], got {traj.shape}")
    if not np.all(np.isfinite(traj[:, :3])):
        raise ValueError("trajectory: t, x, y must be finite")
    if np.any(np.diff(traj[:, 0]) < 0):
        raise ValueError("trajectory: times must be non-decreasing")
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise ValueError(f"rate_hz: expected a positive number, got {rate_hz!r}")
    t0, t1 = traj[0, 0], traj[-1, 0]
    count = int(math.floor((t1 - t0) * rate_hz + 1e-9))
    if count == 0:
        return path.distances(traj[-1:, 1:3])
    times = t0 + np.arange(1, count + 1) / rate_hz
    xs = np.interp(times, traj[:, 0], traj[:, 1])
    ys = np.interp(times, traj[:, 0], traj[:, 2])
    return path.distances(np.stack([xs, ys], axis=1))


def reached_end(path: Path, xy: Sequence[float] | np.ndarray, tolerance_m: float = 0.3) -> bool:
    """The success rule's distance part: is ``xy`` within ``tolerance_m`` of the path's end?"""
    point = np.asarray(xy, dtype=float).reshape(-1)[:2]
    return bool(np.linalg.norm(point - path.xy[-1]) <= tolerance_m)
