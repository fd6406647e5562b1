"""One UAI competition task on one problem: ``solve(graph, evidence, task)``.

The three tasks of the UAI 2014 inference competition, answered for a graph of tables
and evidence given as variable index → value index (as ``.evid`` files hold it):

| task  | answer                                                             |
|-------|--------------------------------------------------------------------|
| MAR   | p(x_v | e) of every variable (observed ones: a point mass), log Z  |
| PR    | log Z (nats; ``log10_z`` for the ``.PR`` file), for a BN log P(e)   |
| MAP   | the most probable assignment of every variable and its log value   |

``method="exact"`` runs the contraction tree of :mod:`pgm.infer.tensor_network`; a
problem beyond ``memory_budget`` raises :class:`~pgm.errors.MemoryBudgetError` before
anything is allocated. ``method="auto"`` decides before contracting
(:mod:`pgm.infer.auto_rule`: the tree's estimated time and memory against fixed
limits) and runs either the same exact contraction or an approximation that stops
within ``approx_seconds``: MAR by IJGP (:mod:`pgm.infer.ijgp`), PR by importance
sampling with the tightened weighted mini-bucket's proposal (:mod:`pgm.infer.wmb`,
:mod:`pgm.infer.wmb_sampling`; the bound on log Z in ``stats["upper_bound"]``, a lower
bound at 95 % in ``stats["lower_bound"]``), MAP by
:func:`pgm.infer.map_search.map_search` (its MPLP dual's bound on the MAP value in
``stats["upper_bound"]``; the same search as :func:`pgm.infer.auto.solve`'s MAP beyond
the budget), which ``method="search"`` also runs at any size. The answer's ``method``
says which ran (``"contract"``, ``"ijgp"``, ``"wmb-is"``, ``"search"``), ``exact``
whether it is exact (a search whose bound meets its value is), ``stats["auto"]`` the
decision and, for IJGP, ``stats["ijgp"]`` its convergence report (never silent: not
converging also warns); for PR's sampling ``stats["wmb"]`` and ``stats["sampling"]``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pgm.errors import ImpossibleEvidenceError, SpecError
from pgm.graph import FactorGraph
from pgm.infer.auto_rule import EXACT_SECONDS, decide
from pgm.infer.budget import BYTES_PER_ENTRY, DEFAULT_MEMORY_BUDGET
from pgm.infer.candidates import impossible_message
from pgm.infer.ijgp import ijgp
from pgm.infer.map_search import map_search
from pgm.infer.tensor_network import contract_tables, log_z_of_tables, map_of_tables
from pgm.infer.wmb import sized_entries, wmb
from pgm.infer.wmb_sampling import wmb_importance
from pgm.tables import LogTables, evaluate

__all__ = [
    "APPROX_SECONDS",
    "BOUND_ENTRIES",
    "IJGP_ENTRIES",
    "IJGP_ITERATIONS",
    "IS_GRACE",
    "IS_SAMPLES",
    "METHODS",
    "TASKS",
    "TaskAnswer",
    "WMB_SHARE",
    "WMB_TOTAL",
    "solve",
]

TASKS = ("MAR", "PR", "MAP")
#: ``exact``: tensor-network contraction, refused beyond the memory budget; ``auto``: the
#: same when :mod:`pgm.infer.auto_rule` finds it cheap enough, else an approximation
#: (module doc: MAR and PR by IJGP, MAP by :func:`pgm.infer.map_search.map_search`), the
#: answer saying which ran and whether it is exact; ``search`` (MAP only): the MAP search
#: at any size, no exact try
METHODS = ("exact", "auto", "search")
APPROX_SECONDS = 12.0
"""Seconds (from the call) after which ``auto``'s approximation stops iterating: the
UAI short limit is 20 s, reading and the answer's checks need the rest."""
IJGP_ENTRIES = 1 << 22
"""States of all IJGP clusters together (32 MB of float64; the cluster size follows from
it, :func:`pgm.infer.ijgp.auto_entries`). Fixed on the development subset (docs)."""
IJGP_ITERATIONS = 50
"""IJGP's iteration cap under ``auto``."""
BOUND_ENTRIES = 1 << 18
"""States a mini-bucket of PR's weighted mini-bucket may have (2 MB of float64). Fixed
on development problems (docs/pgm.md, "PR beyond exact")."""
WMB_SHARE = 0.4
"""PR beyond exact: the share of the time left that tightens the bound (the sampling
gets the rest). Fixed on development problems (docs)."""
WMB_TOTAL = 1 << 23
"""PR beyond exact: the entries all mini-buckets may hold together (64 MB); past it the
mini-buckets are made smaller (powers of two) until they fit, so that one sweep costs
about a second (0.1 CPU s per 10^6 entries measured on the development problems, where
2^18-state mini-buckets hold at most 5.5 · 10^6)."""
IS_GRACE = 4.0
"""PR beyond exact: seconds past ``approx_seconds`` that the sampling may go on while
every weight it drew is zero (then the answer is the upper bound, ``stats`` saying so)."""
IS_SAMPLES = 1_000_000
"""PR beyond exact: the most importance samples drawn (the time limit stops it first on
large problems)."""


@dataclass(frozen=True, eq=False)
class TaskAnswer:
    """The answer to one task.

    | field      | task     | meaning                                                 |
    |------------|----------|---------------------------------------------------------|
    | task       | all      | ``"MAR"``, ``"PR"`` or ``"MAP"``                        |
    | method     | all      | the solver that ran (``"contract"``: tensor network)    |
    | exact      | all      | whether the answer is exact (not an approximation)      |
    | log_z      | MAR, PR  | log Z with the evidence (nats)                          |
    | marginals  | MAR      | per variable a ``(size,)`` array; observed: point mass  |
    | assignment | MAP      | value index per variable (observed at their values)     |
    | log_value  | MAP      | Σ of every table at ``assignment`` (nats)               |
    | stats      | all      | the solver's statistics (times in ms, tree, memory)     |
    """

    task: str
    method: str
    exact: bool
    log_z: float = math.nan
    marginals: tuple[np.ndarray, ...] = ()
    assignment: tuple[int, ...] = ()
    log_value: float = math.nan
    stats: Mapping[str, Any] = field(default_factory=dict)

    @property
    def log10_z(self) -> float:
        """log10 Z, as the ``.PR`` file holds it."""
        return self.log_z / math.log(10.0)


def solve(
    graph: FactorGraph,
    evidence: Mapping[int, int] | None,
    task: str,
    *,
    method: str = "exact",
    memory_budget: int = DEFAULT_MEMORY_BUDGET,
    approx_seconds: float = APPROX_SECONDS,
    exact_seconds: float = EXACT_SECONDS,
    seed: int = 0,
) -> TaskAnswer:
    """Answer ``task`` on ``graph`` given ``evidence`` (variable index → value index).

    With ``method="auto"``: ``exact_seconds`` is the rule's limit on the exact
    contraction's estimated seconds (:mod:`pgm.infer.auto_rule`; raise it for a longer
    time limit), ``approx_seconds`` the time after which an approximation stops
    iterating (its answer then says so; the iteration cap may stop it first), ``seed``
    seeds PR's importance sampling.
    """
    if task not in TASKS:
        raise SpecError(f"unknown UAI task {task!r}; tasks: {', '.join(TASKS)}")
    if method not in METHODS:
        raise SpecError(f"unknown UAI solver method {method!r}; methods: {', '.join(METHODS)}")
    if (
        isinstance(approx_seconds, bool)
        or not isinstance(approx_seconds, (int, float))
        or not approx_seconds > 0
    ):
        raise SpecError(f"approx_seconds must be a positive number, got {approx_seconds!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise SpecError(f"seed must be an integer, got {seed!r}")
    if method == "search" and task != "MAP":
        raise SpecError(f"UAI solver method 'search' answers task MAP only, got {task!r}")
    t0 = time.perf_counter()
    observed = _checked(graph, evidence or {})
    tables = evaluate(graph, None).observe(observed)
    plan, auto = None, None
    if method == "search":
        return _approximate_map(graph, tables, {}, approx_seconds, t0)
    if method == "auto":
        decision = decide(graph, tables, task, memory_budget, exact_seconds=exact_seconds)
        auto = {"auto": decision.report()}
        if not decision.exact:
            return _approximate(graph, tables, observed, task, memory_budget, auto,
                                approx_seconds, seed, t0)  # fmt: skip
        plan = decision.plan
    answer = _exact(graph, tables, observed, task, memory_budget, plan, t0)
    if auto is not None:
        return TaskAnswer(**{**answer.__dict__, "stats": {**answer.stats, **auto}})
    return answer


def _exact(graph, tables, observed, task, memory_budget, plan, t0) -> TaskAnswer:
    if task == "PR":
        log_z, stats = log_z_of_tables(graph, tables, memory_budget, plan)
        return TaskAnswer(task, "contract", True, log_z=log_z, stats=_timed(stats, t0))
    if task == "MAR":
        result = contract_tables(graph, tables, memory_budget, plan)
        if not np.isfinite(result.log_z):
            raise ImpossibleEvidenceError(impossible_message(graph, tables))
        marginals = []
        for v, p in enumerate(result.probs):
            if p is None:  # observed: a point mass on its value
                p = np.zeros(graph.sizes[v])
                p[observed[v]] = 1.0
            marginals.append(p)
        return TaskAnswer(
            task,
            "contract",
            True,
            log_z=result.log_z,
            marginals=tuple(marginals),
            stats=_timed(result.stats, t0),
        )
    log_value, indices, stats = map_of_tables(graph, tables, memory_budget, plan)
    if not np.isfinite(log_value):
        raise ImpossibleEvidenceError(impossible_message(graph, tables))
    return TaskAnswer(
        task,
        "contract",
        True,
        assignment=tuple(int(i) for i in indices),
        log_value=log_value,
        stats=_timed(stats, t0),
    )


def _approximate(
    graph: FactorGraph,
    tables: LogTables,
    observed: Mapping[int, int],
    task: str,
    memory_budget: int,
    auto: dict,
    seconds: float,
    seed: int,
    t0: float,
) -> TaskAnswer:
    """The task answered approximately (``auto`` found exact too costly), within the
    memory budget: IJGP's clusters and the bound's mini-buckets are sized to fit it."""
    bound_entries = max(min(BOUND_ENTRIES, memory_budget // BYTES_PER_ENTRY), 1)
    if task == "MAP":
        return _approximate_map(graph, tables, auto, seconds, t0)
    stats: dict[str, Any] = dict(auto)
    order = tables_order(graph, tables)
    if task == "PR":
        return _approximate_pr(tables, order, bound_entries, stats, seconds, seed, t0)
    remaining = max(seconds - (time.perf_counter() - t0), 0.1)
    # the clusters, their beliefs and a temporary: about three tables' worth of entries
    entries = max(min(IJGP_ENTRIES, memory_budget // (3 * BYTES_PER_ENTRY)), 1)
    result = ijgp(tables, entries_budget=entries, max_iter=IJGP_ITERATIONS,
                  time_limit=remaining, order=order)  # fmt: skip
    stats["ijgp"] = result.report()
    if task == "PR":
        return TaskAnswer(
            task, "ijgp", result.exact, log_z=result.log_partition, stats=_timed(stats, t0)
        )
    if not np.isfinite(result.log_partition):
        raise ImpossibleEvidenceError(impossible_message(graph, tables))
    marginals = []
    for v, size in enumerate(graph.sizes):
        if v in observed:
            p = np.zeros(size)
            p[observed[v]] = 1.0
        else:
            p = np.exp(result.log_beliefs[v, :size])
            p = p / p.sum()
        marginals.append(p)
    return TaskAnswer(
        task, "ijgp", result.exact, log_z=result.log_partition, marginals=tuple(marginals),
        stats=_timed(stats, t0),
    )  # fmt: skip


def _approximate_pr(tables, order, entries, stats, seconds, seed, t0) -> TaskAnswer:
    """log Z by importance sampling with the tightened weighted mini-bucket's proposal
    (:mod:`pgm.infer.wmb_sampling`): the bound is tightened for ``WMB_SHARE`` of the time
    left, the sampling takes the rest; the answer carries the bound and the lower bound."""
    entries = sized_entries(tables, order, WMB_TOTAL, entries)
    left = max(seconds - (time.perf_counter() - t0), 0.1)
    bound = wmb(tables, order, max_entries=entries, max_iter=100, time_limit=WMB_SHARE * left)
    stats.update(estimate="wmb-is", wmb=bound.report(), upper_bound=float(bound.upper))
    stats["upper_bound_log10"] = float(bound.upper) / math.log(10.0)
    if bound.exact:  # no bucket split: the bound is log Z, nothing to sample
        stats.update(lower_bound=float(bound.upper), confidence=1.0, samples=0)
        stats["lower_bound_log10"] = stats["upper_bound_log10"]
        return TaskAnswer("PR", "wmb-is", True, log_z=bound.upper, stats=_timed(stats, t0))
    left = max(seconds - (time.perf_counter() - t0), 0.1)
    found = wmb_importance(tables, bound, samples=IS_SAMPLES, seed=seed, time_limit=left,
                           grace=IS_GRACE)  # fmt: skip
    stats.update(sampling=found.report(), lower_bound=float(found.lower))
    stats.update(confidence=found.confidence, samples=found.samples)
    stats["lower_bound_log10"] = float(found.lower) / math.log(10.0)
    log_z = found.log_z
    if not np.isfinite(log_z):  # every sample had zero weight: the bound, and say so
        stats["estimate"], log_z = "wmb-bound (every sample had zero weight)", bound.upper
    return TaskAnswer("PR", "wmb-is", False, log_z=log_z, stats=_timed(stats, t0))


def _approximate_map(graph, tables, auto, seconds, t0) -> TaskAnswer:
    """MAP by :func:`pgm.infer.map_search.map_search` until ``seconds`` after the call
    (the MPLP dual's bound, annealing, exact tree blocks); exact when its bound meets its
    value."""
    remaining = max(seconds - (time.perf_counter() - t0), 0.1)
    found = map_search(tables, time_limit=remaining)
    value = float(tables.score(found.assignment[None])[0])
    if not np.isfinite(value):
        raise ImpossibleEvidenceError(impossible_message(graph, tables))
    proven = found.gap <= 1e-9 * max(1.0, abs(found.log_value))
    stats = {**auto, "search": found.stats, "upper_bound": float(found.upper)}
    indices = tuple(int(i) for i in tables.full_indices(found.assignment[None])[0])
    return TaskAnswer(
        "MAP", "search", proven, assignment=indices, log_value=value, stats=_timed(stats, t0)
    )


def tables_order(graph: FactorGraph, tables: LogTables) -> tuple[int, ...]:
    """The graph's min-fill elimination order of the unobserved variables."""
    return tuple(
        v for v in graph.elimination_order(tables.observed_set) if v not in tables.observed_set
    )


def _checked(graph: FactorGraph, evidence: Mapping[int, int]) -> dict[int, int]:
    out: dict[int, int] = {}
    n = len(graph.variables)
    for var, value in evidence.items():
        if not 0 <= int(var) < n:
            raise SpecError(f"evidence: variable index {var} out of range (0..{n - 1})")
        if not 0 <= int(value) < graph.sizes[int(var)]:
            raise SpecError(
                f"evidence: value index {value} of variable {var} out of range "
                f"(0..{graph.sizes[int(var)] - 1})"
            )
        out[int(var)] = int(value)
    return out


def _timed(stats: Mapping[str, Any], t0: float) -> dict[str, Any]:
    return {**stats, "solve_ms": (time.perf_counter() - t0) * 1e3}
