"""GA fitness of one rollout (paper §IV): the Eq. 7 line integral with contact penalties."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from training.field import line_integral, robot_to_field

__all__ = ["FitnessWeights", "rollout_fitness", "penalised_fitness"]


@dataclass(frozen=True)
class FitnessWeights:
    """Penalties of the paper's §IV.

    ==========================  =====  ==================================================
    self_contact_factor         0.75   base score × this if any leg–leg contact occurred
    chassis_contact_penalised   True   base score × (1 − fraction of time chassis touched)
    ==========================  =====  ==================================================
    """

    self_contact_factor: float = 0.75
    chassis_contact_penalised: bool = True


def penalised_fitness(
    base_score: float,
    self_contact: bool,
    chassis_contact_fraction: float,
    weights: FitnessWeights = FitnessWeights(),
) -> float:
    """Apply the paper's penalties to a base score.

    ``chassis_contact_fraction`` is the fraction of the rollout's time (0..1) during which
    the chassis touched the terrain.
    """
    frac = float(chassis_contact_fraction)
    if not (0.0 <= frac <= 1.0):
        raise ValueError(f"chassis_contact_fraction: expected a value in [0, 1], got {frac!r}")
    score = float(base_score)
    if self_contact:
        score *= weights.self_contact_factor
    if weights.chassis_contact_penalised:
        score *= 1.0 - frac
    return score


def rollout_fitness(
    trajectory_xy: np.ndarray,
    curvature: float,
    self_contact: bool,
    chassis_contact_fraction: float,
    weights: FitnessWeights = FitnessWeights(),
) -> float:
    """Fitness of a rollout whose base path ``trajectory_xy`` (N, 2) is in its start frame.

    The start frame has its origin at the start position, x along the start heading and
    y to the left; it is mapped to Eq. 7's field frame by :func:`robot_to_field`.
    """
    base = line_integral(robot_to_field(trajectory_xy), curvature)
    return penalised_fitness(base, self_contact, chassis_contact_fraction, weights)
