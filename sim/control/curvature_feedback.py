"""Curvature feedback: correct the B an inference controller asks its graph for.

A trained graph answers "which gait walks curvature B?" only approximately. Measured on
the shipped fig5 model (``benchmarks/turn_response.py``), its answers for
0 <= B <= 0.3 1/m walk about the same curvature as for B = 0, with a bias of up to
0.2 1/m that depends on E; through the mirror for B < 0 the bias flips side. Pure pursuit
alone is a proportional law on the geometry (kappa ~ 2 y / L_d^2 for a lateral offset y),
so such a dead zone leaves offsets of ~0.3 m uncorrected — the size of the 0.3 m success
radius (docs/results.md).

:class:`CurvatureFeedback` closes a loop on the curvature actually walked: at each replan
it measures the curvature walked since the previous one (yaw change over the straight
distance between the two poses: within 1 % of the arc length for the ~0.5 m and
<= 1 1/m of one replan period) and integrates its shortfall against what pure pursuit asked for,

    bias_k = clip(bias_{k-1} + gain * (B_{k-1} - walked_k), -max_bias, +max_bias)
    B_query_k = B_k + bias_k

so a gait that walks less (or more) than it was asked for is asked for more (or less)
next time. It is an integral term on the curvature error, robot- and graph-agnostic; it
is not in the paper (which feeds pure pursuit's curvature to the graph directly), and
``gain = 0`` turns it off.

==================  =====  =========================================================
field               unit   meaning
==================  =====  =========================================================
gain                --     fraction of the last curvature error added to the bias
max_bias_per_m      1/m    the bias is clipped to +- this (anti-windup)
min_distance_m      m      walked curvature is measured only over at least this
                           distance (a robot standing still leaves the bias as is)
==================  =====  =========================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CurvatureFeedback", "CurvatureFeedbackConfig"]


@dataclass(frozen=True)
class CurvatureFeedbackConfig:
    """Settings of :class:`CurvatureFeedback` (module table)."""

    gain: float = 0.5
    max_bias_per_m: float = 0.6
    min_distance_m: float = 0.05

    def __post_init__(self) -> None:
        for name in ("gain", "max_bias_per_m", "min_distance_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"curvature feedback {name}: expected a number >= 0, got {value!r}"
                )


class CurvatureFeedback:
    """The integral loop of the module docstring; one per episode (it keeps state)."""

    def __init__(self, config: CurvatureFeedbackConfig = CurvatureFeedbackConfig()) -> None:
        self.config = config
        self.bias_per_m = 0.0
        self._previous: tuple[float, float, float, float] | None = None

    def query(self, pose: tuple[float, float, float], desired_per_m: float) -> float:
        """B (1/m) to ask the graph for at base ``pose`` (x m, y m, yaw rad) when pure
        pursuit wants ``desired_per_m``; updates the bias from the walk since the last call."""
        x, y, yaw = (float(v) for v in pose)
        desired = float(desired_per_m)
        cfg = self.config
        if self._previous is not None and cfg.gain > 0:
            px, py, pyaw, p_desired = self._previous
            distance = math.hypot(x - px, y - py)
            if distance >= cfg.min_distance_m:
                turned = math.atan2(math.sin(yaw - pyaw), math.cos(yaw - pyaw))
                walked = turned / distance
                bias = self.bias_per_m + cfg.gain * (p_desired - walked)
                self.bias_per_m = min(max(bias, -cfg.max_bias_per_m), cfg.max_bias_per_m)
        self._previous = (x, y, yaw, desired)
        return desired + self.bias_per_m
