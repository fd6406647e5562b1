"""How and where the episodes of a cell fail, and the step and body heights chosen
against the obstacles (SPEC §6.11), from the records alone.

* :func:`failure_mode`: ``success``, ``stuck``, ``time_limit``, ``tipped`` (tipped over)
  or ``other`` (a non-finite state, or any reason this list does not know), from the
  record's ``success`` and ``failure_reason`` (the primary rule).
* :func:`end_progress_fraction`: the progress (:func:`sim.evaluation.success_rules.progress_m`)
  at the episode's last row over the path's length, 0..1: where along the path it ended.
* :func:`height_summary`: over a cell's replans, the median and 10th / 90th percentiles
  of the chosen step height b and body height h (m), and the share of replans with
  b <= the cell's obstacle level (its maximum obstacle height: the board height, or the
  ramp's top, which the robot meets at the path's end).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from sim.evaluation.success_rules import record_verdicts

__all__ = [
    "FAILURE_MODES",
    "end_progress_fraction",
    "failure_counts",
    "failure_mode",
    "height_summary",
]

FAILURE_MODES = ("stuck", "time_limit", "tipped", "other")
_REASONS = {"stuck": "stuck", "time_limit": "time_limit", "tipped_over": "tipped"}


def failure_mode(record: Mapping) -> str:
    """``success`` or one of :data:`FAILURE_MODES`."""
    if record["success"]:
        return "success"
    return _REASONS.get(str(record.get("failure_reason")), "other")


def failure_counts(records: Sequence[Mapping]) -> dict[str, int]:
    """{mode: episodes} for every mode of :data:`FAILURE_MODES` (zeros included)."""
    counts = dict.fromkeys(FAILURE_MODES, 0)
    for rec in records:
        mode = failure_mode(rec)
        if mode != "success":
            counts[mode] += 1
    return counts


def end_progress_fraction(record: Mapping) -> float:
    """Progress at the episode's end / the path's length (0..1; 0 without a trajectory)."""
    return float(record_verdicts(record)["end_progress_fraction"])


def height_summary(records: Sequence[Mapping], level_m: float) -> dict[str, float]:
    """b and h over the replans of ``records`` (m) against the obstacle level ``level_m``:
    ``b_median_m``, ``b_p10_m``, ``b_p90_m``, the same for ``h``, ``b_le_level_fraction``
    and ``replans_with_b`` (NaN figures when no replan records b)."""
    b, h = [], []
    for rec in records:
        for r in rec.get("replans", []):
            params = r.get("params") or {}
            if params.get("b") is not None:
                b.append(float(params["b"]))
            if params.get("h") is not None:
                h.append(float(params["h"]))
    out: dict[str, float] = {"replans_with_b": len(b)}
    for name, values in (("b", b), ("h", h)):
        data = np.asarray(values, dtype=float)
        if len(data):
            p10, median, p90 = np.quantile(data, [0.1, 0.5, 0.9])
        else:
            p10 = median = p90 = math.nan
        out[f"{name}_median_m"], out[f"{name}_p10_m"], out[f"{name}_p90_m"] = (
            float(median),
            float(p10),
            float(p90),
        )
    # a small tolerance: b and level are both decimal metres (0.05 vs 0.05000000001)
    out["b_le_level_fraction"] = (
        float(np.mean(np.asarray(b) <= level_m + 1e-9))
        if b and math.isfinite(level_m)
        else math.nan
    )
    return out
