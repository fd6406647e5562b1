"""Success of an episode under the primary rule and two alternatives fixed in advance
(SPEC §6.12), the alternatives recomputed from the record alone.

==================  =======================================================================
rule                an episode succeeds when ...
==================  =======================================================================
``primary``         the record's ``success``: the env's rule, the base within
                    ``goal_tolerance_m`` (0.3 m) of the path's last waypoint before the time
                    limit, without tipping over or getting stuck (``sim.episodes.env``)
``end_0.5m``        some trajectory row puts the base within 0.5 m of the last waypoint
``progress_98``     some trajectory row has progress >= 98 % of the path's length while the
                    base is within 0.5 m of the path (or the episode was stopped at the
                    primary goal first: censored, counted as a success, see below)
==================  =======================================================================

**Progress** is the arc length of the base's closest point on the path polyline (the
closest-point rule of :mod:`sim.world.paths`), taken over the rows where the base is
within 0.5 m of the path and never decreasing (a running maximum): a robot that wanders
off the path keeps the progress it made on it. Because it is the closest point of the
whole polyline, a path that comes back within about 1 m of itself could let a row
count progress on the later part; the built-in paths do not.

**Censoring.** The env ends an episode when the primary rule succeeds, about 4 % of
the path's length before its end (0.3 m on paths of 6-7 m), so an episode that succeeded
under the primary rule has no rows beyond it and rarely shows progress >= 98 %. Such an
episode (primary success, no progress >= 98 % shown, the last row within the goal
tolerance: :func:`stopped_at_goal`) **counts as a success under** ``progress_98``: it
ended at the path's end, and what it would have done over the last 2 % cannot be
observed. The reports count these censored successes beside the column (``(c N)``), so a
reader sees how much of the rule's rate rests on them; the rule separates controllers
only through the episodes that did not reach the primary goal.

Both alternatives read only the trajectory ([t, x, y, yaw] rows at >= 10 Hz) and
``path_xy``, so a primary success counts under an alternative only if its trajectory
shows it. The rows are all before the episode ended; an episode that ended by tipping
over (or a non-finite state) loses its last row, the one that tipped, so it counts only
if it got there before.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = [
    "END_RADIUS_M",
    "PATH_CORRIDOR_M",
    "PROGRESS_FRACTION",
    "RULES",
    "RULE_LABELS",
    "progress_m",
    "record_verdicts",
    "stopped_at_goal",
    "success_flags",
    "success_under",
]

RULES = ("primary", "end_0.5m", "progress_98")
RULE_LABELS = {
    "primary": "within 0.3 m of the end (primary)",
    "end_0.5m": "within 0.5 m of the end",
    "progress_98": "progress ≥ 98 % within 0.5 m of the path",
}
END_RADIUS_M = 0.5
PATH_CORRIDOR_M = 0.5
PROGRESS_FRACTION = 0.98
_ENDED_BY_FALLING = ("tipped_over", "nan_state")


def _arrays(record: Mapping) -> tuple[np.ndarray, np.ndarray]:
    """(path (N, 2), base xy (T, 2)) of a record, without the tipping row."""
    for key in ("path_xy", "trajectory"):
        if key not in record:
            raise ValueError(f"record: expected the key {key!r}")
    path = np.asarray(record["path_xy"], dtype=float)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2:
        raise ValueError(f"record.path_xy: expected (N >= 2, 2) waypoints, got {path.shape}")
    traj = np.asarray(record["trajectory"], dtype=float)
    if traj.size == 0:
        return path, np.zeros((0, 2))
    if traj.ndim != 2 or traj.shape[1] != 4:
        raise ValueError(f"record.trajectory: expected rows [t, x, y, yaw], got {traj.shape}")
    if record.get("failure_reason") in _ENDED_BY_FALLING:
        traj = traj[:-1]
    return path, traj[:, 1:3]


def _project(path: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance m, arc length m of the closest polyline point) of each of ``points``."""
    ax, ay = path[:-1, 0], path[:-1, 1]
    bx, by = path[1:, 0] - ax, path[1:, 1] - ay
    seg = np.hypot(bx, by)
    seg2 = np.where(seg > 0, seg * seg, 1.0)  # a repeated waypoint: its point, t = 0
    cumulative = np.concatenate([[0.0], np.cumsum(seg)])
    # x and y apart, (T, S) each: the same arithmetic as sim.world.paths, without the
    # (T, S, 2) temporaries (the reports project every row of every record)
    px = points[:, :1] - ax[None]
    py = points[:, 1:2] - ay[None]
    t = np.clip((px * bx + py * by) / seg2, 0.0, 1.0)
    px -= t * bx
    py -= t * by
    d2 = px * px + py * py
    best = np.argmin(d2, axis=1)
    rows = np.arange(len(points))
    return np.sqrt(d2[rows, best]), cumulative[best] + t[rows, best] * seg[best]


def progress_m(record: Mapping) -> tuple[np.ndarray, float]:
    """(progress (T,) m at each kept trajectory row, the path's length m): see the module
    docstring (running maximum over the rows within 0.5 m of the path; 0 before any)."""
    path, xy = _arrays(record)
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    if len(xy) == 0:
        return np.zeros(0), length
    dist, s = _project(path, xy)
    on_path = np.where(dist <= PATH_CORRIDOR_M, s, 0.0)
    return np.maximum.accumulate(on_path), length


def record_verdicts(record: Mapping, goal_tolerance_m: float = 0.3) -> dict:
    """Everything the reports read from one record's trajectory, in one projection:
    ``flags`` ({rule: success}), ``stopped_at_goal`` (see :func:`stopped_at_goal`) and
    ``end_progress_fraction`` (progress at the last kept row / the path's length, 0..1)."""
    path, xy = _arrays(record)
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    if len(xy):
        dist, s = _project(path, xy)
        final = float(np.max(np.where(dist <= PATH_CORRIDOR_M, s, 0.0)))
        to_end = np.hypot(*(xy - path[-1]).T)
    else:
        final, to_end = 0.0, np.zeros(0)
    progressed = bool(len(xy)) and final >= PROGRESS_FRACTION * length
    primary = bool(record["success"])
    stopped = (
        primary
        and not progressed
        and bool(len(xy))
        and float(to_end[-1]) <= goal_tolerance_m + 1e-9
    )
    flags = {
        "primary": primary,
        "end_0.5m": bool(np.any(to_end <= END_RADIUS_M)),
        # a censored episode (the env stopped it at the primary goal, at the path's end)
        # counts: the rule cannot be observed past the env's stop, and the robot was there
        "progress_98": progressed or stopped,
    }
    fraction = min(final / length, 1.0) if length > 0 else 0.0
    return {"flags": flags, "stopped_at_goal": stopped, "end_progress_fraction": fraction}


def success_flags(record: Mapping) -> dict[str, bool]:
    """{rule: success} for every rule of :data:`RULES`."""
    return record_verdicts(record)["flags"]


def success_under(record: Mapping, rule: str) -> bool:
    """Whether ``record`` succeeded under ``rule`` (one of :data:`RULES`)."""
    if rule not in RULES:
        raise ValueError(f"rule: expected one of {', '.join(RULES)}, got {rule!r}")
    if rule == "primary":
        return bool(record["success"])
    return success_flags(record)[rule]


def stopped_at_goal(record: Mapping, goal_tolerance_m: float = 0.3) -> bool:
    """Whether the record is a primary success that ended on reaching the goal disc of
    radius ``goal_tolerance_m`` (m) before showing progress >= 98 %, so that its
    ``progress_98`` verdict is censored (see the module docstring)."""
    return record_verdicts(record, goal_tolerance_m)["stopped_at_goal"]
