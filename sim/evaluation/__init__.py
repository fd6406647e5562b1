"""Reading episodes afterwards: metrics, confidence intervals, path plots.

:mod:`~sim.evaluation.metrics` (per-episode metrics from a record),
:mod:`~sim.evaluation.intervals` (Wilson and bootstrap intervals for a benchmark's cells),
:mod:`~sim.evaluation.paired` (paired tests and intervals of two variants, for the
ablation), :mod:`~sim.evaluation.choices` (what the filter and s(P) did at a replan)
and :mod:`~sim.evaluation.plots` (desired path vs executed trajectories). Builds on
:mod:`sim.world` (paths) only. Every public name of these modules is re-exported here
(docs/sim.md).
"""

from sim.evaluation.choices import (
    ChoiceCounts,
    ReplanChoice,
    choice_counts,
    replan_choice,
)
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
from sim.evaluation.paired import (
    PairedMetric,
    PairedSuccess,
    holm,
    mcnemar_exact,
    newcombe_paired,
    pair_seed,
    paired_bootstrap,
    paired_metric,
    paired_success,
    sign_flip_p,
)
from sim.evaluation.plots import (
    PathPanel,
    draw_paths,
    plot_path_grid,
    plot_paths,
)

__all__ = [
    "ChoiceCounts",
    "EpisodeMetrics",
    "GRAVITY_MPS2",
    "Interval",
    "PairedMetric",
    "PairedSuccess",
    "PathPanel",
    "ReplanChoice",
    "bootstrap_mean",
    "choice_counts",
    "distance_walked_m",
    "draw_paths",
    "episode_metrics",
    "holm",
    "mcnemar_exact",
    "mechanical_work_j",
    "newcombe_paired",
    "pair_seed",
    "paired_bootstrap",
    "paired_metric",
    "paired_success",
    "plot_path_grid",
    "plot_paths",
    "replan_choice",
    "sign_flip_p",
    "wilson",
]
