"""Reading episodes afterwards: metrics, confidence intervals, path plots.

:mod:`~sim.evaluation.metrics` (per-episode metrics from a record),
:mod:`~sim.evaluation.intervals` (Wilson and bootstrap intervals for a benchmark's cells)
and :mod:`~sim.evaluation.plots` (desired path vs executed trajectories). Builds on
:mod:`sim.world` (paths) only. Every public name of these modules is re-exported here
(docs/sim.md).
"""

from sim.evaluation.intervals import (
    Interval,
    bootstrap_mean,
    wilson,
)
from sim.evaluation.metrics import (
    GRAVITY_MPS2,
    EpisodeMetrics,
    distance_walked_m,
    episode_metrics,
    mechanical_work_j,
)
from sim.evaluation.plots import (
    PathPanel,
    draw_paths,
    plot_path_grid,
    plot_paths,
)

__all__ = [
    "EpisodeMetrics",
    "GRAVITY_MPS2",
    "Interval",
    "PathPanel",
    "bootstrap_mean",
    "distance_walked_m",
    "draw_paths",
    "episode_metrics",
    "mechanical_work_j",
    "plot_path_grid",
    "plot_paths",
    "wilson",
]
