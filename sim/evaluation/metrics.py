"""Per-episode benchmark metrics, computed from an episode's record (SPEC §6.11, §8).

Every metric is recomputable from ``episodes.jsonl``: the record's ``trajectory`` rows
[t s, x m, y m, yaw rad] (base pose, >= 10 Hz), ``success``, and what the episode loop
measured and recorded: ``energy_J`` (mechanical work, Σ over joints and physics steps of
|τ·ω|·dt, see :func:`mechanical_work_j`) and ``chassis_contact_fraction``.

==========================  =====  ==================================================
metric                      unit   definition
==========================  =====  ==================================================
``distance_m``              m      length of the base's xy track: Σ of the distances
                                   between consecutive trajectory rows
``time_to_goal_s``          s      the last trajectory time when the episode succeeded,
                                   null otherwise
``mean_speed_mps``          m/s    distance_m / the episode's duration (last minus
                                   first trajectory time); null for a zero duration
``cost_of_transport``       --     energy_J / (m g distance_m), m the robot's total
                                   mass; null when the robot did not move (distance_m
                                   < ``min_distance_m``, 0.1 m: the stuck rule's
                                   distance) or energy_J is missing
``chassis_contact_fraction``  --   fraction of physics steps with the chassis touching
                                   terrain, as recorded
==========================  =====  ==================================================

Why the base track for distance: it is what the robot walked, detours included (the
denominator of a cost of transport is distance travelled, not path progress).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = [
    "GRAVITY_MPS2",
    "EpisodeMetrics",
    "distance_walked_m",
    "episode_metrics",
    "mechanical_work_j",
]

GRAVITY_MPS2 = 9.81
_MIN_DISTANCE_M = 0.1


def mechanical_work_j(torques_nm: np.ndarray, velocities_rad_s: np.ndarray, dt_s: float) -> float:
    """Σ |τ·ω|·dt (J) over steps and joints; ``torques_nm`` and ``velocities_rad_s`` (T, J)."""
    tau = np.asarray(torques_nm, dtype=float)
    omega = np.asarray(velocities_rad_s, dtype=float)
    if tau.shape != omega.shape:
        raise ValueError(
            f"velocities_rad_s: expected the torques' shape {tau.shape}, got {omega.shape}"
        )
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"dt_s: expected a positive finite number, got {dt_s!r}")
    return float(np.sum(np.abs(tau * omega)) * dt_s)


def distance_walked_m(trajectory: np.ndarray) -> float:
    """Length (m) of the xy track of ``trajectory`` rows [t, x, y, yaw] (T, 4)."""
    traj = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if len(traj) < 2:
        return 0.0
    return float(np.sum(np.hypot(np.diff(traj[:, 1]), np.diff(traj[:, 2]))))


@dataclass(frozen=True)
class EpisodeMetrics:
    """The derived metrics of one episode (None = undefined; see the module docstring)."""

    distance_m: float
    time_to_goal_s: float | None
    mean_speed_mps: float | None
    cost_of_transport: float | None
    chassis_contact_fraction: float | None

    def as_dict(self) -> dict:
        return {
            "distance_m": self.distance_m,
            "time_to_goal_s": self.time_to_goal_s,
            "mean_speed_mps": self.mean_speed_mps,
            "cost_of_transport": self.cost_of_transport,
            "chassis_contact_fraction": self.chassis_contact_fraction,
        }


def episode_metrics(
    record: Mapping, mass_kg: float, min_distance_m: float = _MIN_DISTANCE_M
) -> EpisodeMetrics:
    """The metrics of one ``episodes.jsonl`` record (a mapping with ``trajectory`` and
    ``success``; ``energy_J`` and ``chassis_contact_fraction`` when recorded).

    ``mass_kg``: the robot's total mass (``sim.world.robot.RobotGeometry().total_mass_kg``).
    """
    if not (isinstance(mass_kg, (int, float)) and math.isfinite(mass_kg) and mass_kg > 0):
        raise ValueError(f"mass_kg: expected a positive finite number, got {mass_kg!r}")
    if "trajectory" not in record or "success" not in record:
        raise ValueError("record: expected the keys 'trajectory' and 'success'")
    traj = np.asarray(record["trajectory"], dtype=float).reshape(-1, 4)
    if not np.all(np.isfinite(traj)):
        raise ValueError("record.trajectory: expected finite rows [t, x, y, yaw]")
    distance = distance_walked_m(traj)
    duration = float(traj[-1, 0] - traj[0, 0]) if len(traj) else 0.0
    time_to_goal = float(traj[-1, 0]) if record["success"] and len(traj) else None
    speed = distance / duration if duration > 0 else None
    energy = record.get("energy_J")
    cot = None
    if energy is not None and distance >= min_distance_m:
        cot = float(energy) / (mass_kg * GRAVITY_MPS2 * distance)
    contact = record.get("chassis_contact_fraction")
    return EpisodeMetrics(
        distance_m=distance,
        time_to_goal_s=time_to_goal,
        mean_speed_mps=speed,
        cost_of_transport=cot,
        chassis_contact_fraction=None if contact is None else float(contact),
    )
