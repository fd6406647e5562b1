"""Super-elliptical CPG for a hexapod: parameters, geometry, dynamics (proposed and
legacy), batched integration, convergence time and the candidate filter/score.

The public API is everything in ``__all__`` below; docs/cpg.md has the equations.
"""

from __future__ import annotations

from cpg.config import FORMULATIONS, CPGConfig
from cpg.convergence import (
    candidate_scores,
    convergence_times,
    horizon_filter,
    is_stable,
    stable_mask,
)
from cpg.dynamics import OscillatorBatch, coupling_factor, integrate, phase_errors, wrap_angle
from cpg.feet import foot_targets
from cpg.geometry import (
    gradient,
    phase,
    phase_to_uniform,
    point_at_phase,
    point_at_uniform_phase,
    scale,
    superellipse,
    uniform_phase,
    uniform_phase_table,
    uniform_to_phase,
    unit_normal,
    unit_perimeter,
    unit_tangent,
)
from cpg.network import CPG, CPGDivergenceError
from cpg.params import DEFAULT_DOMAINS, GAIT_OFFSETS, PARAM_NAMES, GaitParams, mirror

__all__ = [
    "CPG",
    "CPGConfig",
    "CPGDivergenceError",
    "DEFAULT_DOMAINS",
    "FORMULATIONS",
    "GAIT_OFFSETS",
    "GaitParams",
    "OscillatorBatch",
    "PARAM_NAMES",
    "candidate_scores",
    "convergence_times",
    "coupling_factor",
    "foot_targets",
    "gradient",
    "horizon_filter",
    "integrate",
    "is_stable",
    "mirror",
    "phase",
    "phase_errors",
    "phase_to_uniform",
    "point_at_phase",
    "point_at_uniform_phase",
    "scale",
    "stable_mask",
    "superellipse",
    "unit_normal",
    "unit_perimeter",
    "uniform_phase",
    "uniform_phase_table",
    "uniform_to_phase",
    "unit_tangent",
    "wrap_angle",
]
