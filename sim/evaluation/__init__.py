"""Reading episodes afterwards: metrics, success rules, failure modes, confidence
intervals, path plots.

:mod:`~sim.evaluation.metrics` (per-episode metrics from a record),
:mod:`~sim.evaluation.success_rules` (success under the primary rule and two
alternatives), :mod:`~sim.evaluation.failure_modes` (how and where episodes fail, b and h
against the obstacles), :mod:`~sim.evaluation.rule_changes` (where a comparison changes
with the rule), :mod:`~sim.evaluation.intervals` (Wilson and bootstrap intervals for a
benchmark's cells), :mod:`~sim.evaluation.paired` (paired tests and intervals of two
variants, for the ablation), :mod:`~sim.evaluation.choices` (what the filter and s(P)
did at a replan) and :mod:`~sim.evaluation.plots` (desired path vs executed
trajectories). Builds on :mod:`sim.world` (paths) only. Every public name of these
modules is re-exported here (docs/sim.md).
"""

from sim.evaluation.choices import (
    ChoiceCounts,
    ReplanChoice,
    choice_counts,
    replan_choice,
)
from sim.evaluation.failure_modes import (
    FAILURE_MODES,
    end_progress_fraction,
    failure_counts,
    failure_mode,
    height_summary,
)
from sim.evaluation.intervals import (
    EPISODE_KEY_FIELDS,
    Interval,
    bootstrap_mean,
    bootstrap_records,
    record_set_seed,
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
from sim.evaluation.rule_changes import (
    verdict,
    verdict_changes,
    verdict_changes_markdown,
)
from sim.evaluation.success_rules import (
    END_RADIUS_M,
    PATH_CORRIDOR_M,
    PROGRESS_FRACTION,
    RULE_LABELS,
    RULES,
    progress_m,
    record_verdicts,
    stopped_at_goal,
    success_flags,
    success_under,
)

__all__ = [
    "ChoiceCounts",
    "END_RADIUS_M",
    "EPISODE_KEY_FIELDS",
    "EpisodeMetrics",
    "FAILURE_MODES",
    "GRAVITY_MPS2",
    "Interval",
    "PATH_CORRIDOR_M",
    "PROGRESS_FRACTION",
    "PairedMetric",
    "PairedSuccess",
    "PathPanel",
    "RULES",
    "RULE_LABELS",
    "ReplanChoice",
    "bootstrap_mean",
    "bootstrap_records",
    "choice_counts",
    "distance_walked_m",
    "draw_paths",
    "end_progress_fraction",
    "episode_metrics",
    "failure_counts",
    "failure_mode",
    "height_summary",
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
    "progress_m",
    "record_set_seed",
    "record_verdicts",
    "replan_choice",
    "sign_flip_p",
    "stopped_at_goal",
    "success_flags",
    "success_under",
    "verdict",
    "verdict_changes",
    "verdict_changes_markdown",
    "wilson",
]
