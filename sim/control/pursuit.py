"""Pure pursuit (Coulter 1992, the paper's [18]): desired curvature B from a lookahead goal.

The goal point is where the circle of radius L_d around the robot first crosses the path
ahead of the robot's progress s; the arc through the robot, tangent to its heading, that
passes through the goal has curvature

    kappa = 2 sin(alpha) / L_d        (1/m, kappa > 0 turns left)

with alpha the goal's bearing in the body frame (x forward, y left).

Progress s (arc length of the closest path point, m) is taken from the whole path on the
first call, then searched only within ``search_window_m`` ahead of the previous progress,
and never decreases, so a robot near a place where the path comes back on itself keeps
following the part it is on.

Special cases, all continuous with the formula:

* the robot is L_d or more from the path (no crossing ahead): goal = the closest path
  point (where the crossing tends to as the distance grows to L_d), and the true goal
  distance ell >= L_d replaces L_d (the arc through the goal), so the robot heads back;
* the end of the path is inside the circle: goal = path end, distance L_d kept, so
  |kappa| <= 2 / L_d when the goal is close;
* goal behind the robot (|alpha| > pi/2): sin(alpha) would shrink towards 0 as the goal
  moves directly behind, which would drive the robot away from it; instead
  kappa = sign(alpha) * 2 / L_d (the maximal pure-pursuit curvature, reached at
  |alpha| = pi/2, so kappa stays continuous), turning towards the goal's side; a goal
  exactly behind (alpha = pi) turns left.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.world.paths import Path, _project_points

__all__ = ["PurePursuit", "PurePursuitConfig", "pure_pursuit_curvature"]


@dataclass(frozen=True)
class PurePursuitConfig:
    """Pure-pursuit settings.

    ===============  =====  =========================================================
    field            unit   meaning
    ===============  =====  =========================================================
    lookahead_m      m      L_d, radius of the lookahead circle (1.5: the robot turns
                            no tighter than r ~ 1.85 m, and with a shorter L_d the
                            goal at path 3's corners falls inside that circle and the
                            robot orbits; see docs/sim_perception.md)
    search_window_m  m      how far beyond the previous progress the closest path
                            point is searched (> distance walked between calls)
    ===============  =====  =========================================================
    """

    lookahead_m: float = 1.5
    search_window_m: float = 1.5

    def __post_init__(self) -> None:
        for name in ("lookahead_m", "search_window_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive number of metres, got {value!r}")


def _check_pose(pose: Sequence[float]) -> tuple[float, float, float]:
    if len(pose) != 3:
        raise ValueError(f"pose: expected (x, y, yaw), got {pose!r}")
    x, y, yaw = (float(v) for v in pose)
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise ValueError(f"pose: expected finite (x, y, yaw), got {pose!r}")
    return x, y, yaw


def pure_pursuit_curvature(
    goal_xy: Sequence[float] | np.ndarray,
    pose: Sequence[float],
    distance_m: float | None = None,
) -> float:
    """kappa = 2 sin(alpha) / ell for a goal at bearing alpha (1/m, > 0 turns left).

    ``ell`` is ``distance_m`` if given (the lookahead L_d), else the distance to the goal.
    A goal behind the robot (|alpha| > pi/2) gives sign(alpha) * 2 / ell (alpha = pi: left).
    """
    x, y, yaw = _check_pose(pose)
    gx, gy = (float(v) for v in np.asarray(goal_xy, dtype=float).reshape(2))
    dx, dy = gx - x, gy - y
    ell = math.hypot(dx, dy) if distance_m is None else float(distance_m)
    if not (ell > 0 and math.isfinite(ell)):
        raise ValueError(f"goal distance: expected a positive number of metres, got {ell!r}")
    # Bearing in the body frame, in (-pi, pi].
    alpha = math.atan2(
        -math.sin(yaw) * dx + math.cos(yaw) * dy, math.cos(yaw) * dx + math.sin(yaw) * dy
    )
    if abs(alpha) > math.pi / 2:
        return (2.0 if alpha >= 0 else -2.0) / ell
    return 2.0 * math.sin(alpha) / ell


class PurePursuit:
    """Stateful pure-pursuit tracker of one path (one per episode).

    ``curvature(pose)`` updates the progress and the goal and returns kappa (1/m);
    ``goal`` (2,) m and ``progress_m`` m hold the latest values.
    """

    def __init__(self, path: Path, config: PurePursuitConfig = PurePursuitConfig()) -> None:
        self.path = path
        self.config = config
        self.progress_m = 0.0
        self.goal = path.xy[0].copy()
        self._tracking = False

    def _update_progress(self, position: np.ndarray) -> float:
        path = self.path
        if not self._tracking:
            # First call: the closest point of the whole path.
            self._tracking = True
            self.progress_m = path.project(position)[1]
            return self.progress_m
        lo = self.progress_m
        hi = min(lo + self.config.search_window_m, path.length_m)
        cumulative = path.cumulative_m
        inner = np.nonzero((cumulative > lo) & (cumulative < hi))[0]
        window = np.concatenate([[path.point_at(lo)], path.xy[inner], [path.point_at(hi)]])
        if hi <= lo or len(window) < 2:
            return lo
        # Drop a zero-length first/last piece (progress exactly on a waypoint).
        pieces = np.linalg.norm(np.diff(window, axis=0), axis=1)
        keep = pieces > 1e-12
        if not keep.all():
            window = window[np.concatenate([[True], keep])]
            if len(window) < 2:
                return lo
            pieces = np.linalg.norm(np.diff(window, axis=0), axis=1)
        # Path(window).project without building (and validating) a Path: the same arrays
        cumulative = np.concatenate([[0.0], np.cumsum(pieces)])
        _, s_local = _project_points(window, cumulative, position[None])
        self.progress_m = lo + float(s_local[0])
        return self.progress_m

    def _goal(self, position: np.ndarray) -> tuple[np.ndarray, float | None]:
        """(goal point, distance to put in the formula: None = the true distance)."""
        path = self.path
        lookahead = self.config.lookahead_m
        s = self.progress_m
        start = path.point_at(s)
        if np.linalg.norm(start - position) >= lookahead:
            return start, None
        first = int(np.searchsorted(path.cumulative_m, s, side="right"))
        ahead = path.xy[first:]
        far = np.nonzero(np.linalg.norm(ahead - position, axis=1) >= lookahead)[0]
        if len(far) == 0:
            return path.end, lookahead
        j = first + int(far[0])
        a = start if j == first else path.xy[j - 1]
        b = path.xy[j]
        # |a + t (b - a) - p| = L_d with |a - p| < L_d <= |b - p|: the root in (0, 1].
        ab, ap = b - a, a - position
        qa, qb, qc = ab @ ab, 2.0 * (ab @ ap), ap @ ap - lookahead**2
        t = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
        return a + min(max(t, 0.0), 1.0) * ab, lookahead

    def curvature(self, pose: Sequence[float]) -> float:
        """Desired curvature kappa (1/m, > 0 turns left) for the base pose (x m, y m, yaw rad)."""
        x, y, yaw = _check_pose(pose)
        position = np.array([x, y])
        self._update_progress(position)
        goal, distance = self._goal(position)
        self.goal = goal
        return pure_pursuit_curvature(goal, (x, y, yaw), distance)
