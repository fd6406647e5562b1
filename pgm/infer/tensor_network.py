"""Exact inference on a graph's (conditioned) tables by tensor-network contraction.

Glue between :class:`~pgm.tables.LogTables` and the contraction kernels: the tables
with an empty scope (fully observed) are constants of log Z; the others are the
network's leaves, after every table that another one's scope covers has been
multiplied into it (:mod:`pgm.infer.absorb`: fewer, equally large steps). The
contraction tree (:func:`~pgm.infer.contraction_plan.plan_contraction`) depends on the
scopes only, so it is cached on the graph per evidence pattern; the
memory it needs is checked against the budget before anything is allocated.

| function                | answers                               | kernel                 |
|-------------------------|---------------------------------------|------------------------|
| :func:`contract_tables` | log Z, every free variable's marginal | ``contract``           |
| :func:`log_z_of_tables` | log Z                                 | its forward pass alone |
| :func:`map_of_tables`   | the MAP value and one assignment      | ``contract_map``       |

The kernels run inside :func:`~pgm.infer.kernel_scope.kernel_scope`: BLAS
single-threaded (on a shared machine a multi-threaded BLAS on small matrices was up to
80× slower in our measurements, and one thread makes the sums' rounding the same on
every machine) and new arrays on ordinary pages, not transparent huge pages (whose
faults cost up to 10× the contraction's own work on the development machine).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from pgm.errors import MemoryBudgetError
from pgm.graph import FactorGraph
from pgm.infer.absorb import absorb, absorption
from pgm.infer.contract import contract_log_z, contract_marginals
from pgm.infer.contract_map import contract_map
from pgm.infer.contraction_plan import ContractionPlan, plan_contraction
from pgm.infer.kernel_scope import BLAS_THREADING_MIN, kernel_scope
from pgm.tables import LogTables

__all__ = [
    "ContractedMarginals",
    "contract_tables",
    "contraction_bytes",
    "log_z_of_tables",
    "map_of_tables",
    "plan_of_tables",
]

BYTES_PER_ENTRY = 8


@dataclass(frozen=True, eq=False)
class ContractedMarginals:
    """``log_z`` (nats) and ``probs[v]`` (p(x_v | e), shape ``(sizes[v],)``) for every
    unobserved variable ``v`` (uniform for one in no table), ``None`` for observed ones."""

    log_z: float
    probs: tuple[np.ndarray | None, ...]
    stats: dict[str, Any]


def _network(tables: LogTables, graph: FactorGraph | None, with_arrays: bool = True):
    """The leaves (tables with a scope, each covered table absorbed into one that covers
    it: :mod:`pgm.infer.absorb`), their arrays (``None`` without ``with_arrays``), and the
    constant of log Z: the fully observed tables, plus log(size) for each free variable
    in no table (it multiplies Z by its number of values)."""
    leaves, arrays = [], []
    constant = 0.0
    for axes, t in zip(tables.axes, tables.tables):
        if axes:
            leaves.append(axes)
            arrays.append(t)
        else:
            constant += float(t)
    held = {a for axes in leaves for a in axes}
    observed = tables.observed_set
    for v, size in enumerate(tables.sizes):
        if v not in held and v not in observed:
            constant += float(np.log(size))

    def decide() -> tuple[list[int], list[int]]:
        return absorption(tables.sizes, leaves)

    # from the scopes alone: cached with the tree, per evidence pattern
    key = ("absorbed tables", tables.observed_set)
    decision = decide() if graph is None else graph.memo(key, decide)
    if not with_arrays:
        return [tuple(leaves[i]) for i in decision[0]], None, constant
    leaves, arrays = absorb(tables.sizes, leaves, arrays, decision)
    return leaves, arrays, constant


def plan_of_tables(
    graph: FactorGraph | None,
    tables: LogTables,
    search_budget: float | None = None,
    search_seconds: float | None = None,
) -> ContractionPlan:
    """The contraction tree of ``tables`` (cached on ``graph`` per observed set,
    ``search_budget`` and ``search_seconds``: see
    :func:`~pgm.infer.contraction_plan.plan_contraction`; a tree whose searches the
    wall clock cut short is cached as found)."""

    def compute() -> ContractionPlan:
        leaves, _, _ = _network(tables, graph, with_arrays=False)
        return plan_contraction(
            tables.sizes, leaves, search_budget=search_budget, search_seconds=search_seconds
        )

    if graph is None:
        return compute()
    key: tuple = ("contraction plan", tables.observed_set)
    if search_budget is not None:
        key = (*key, search_budget)
    if search_seconds is not None:
        key = (*key, "wall", search_seconds)
    return graph.memo(key, compute)


def contraction_bytes(plan: ContractionPlan, marginals: bool) -> int:
    """Bytes a contraction along ``plan`` holds at most at once (an upper bound).

    log Z: the live tensors never exceed every intermediate together, and a step adds
    two laid-out copies of its operands; marginals keep every forward tensor for the
    backward pass and add the environments, at most as many again.
    """
    temporaries = 3 * plan.largest
    held = plan.total_entries * (2 if marginals else 1)
    return BYTES_PER_ENTRY * (held + temporaries)


def _threaded(plan: ContractionPlan) -> bool:
    """Whether some step of ``plan`` is large enough for BLAS to run it on threads."""
    return any(step.union >= BLAS_THREADING_MIN for step in plan.steps)


def _check(who: str, plan: ContractionPlan, budget: int, marginals: bool) -> int:
    need = contraction_bytes(plan, marginals)
    if need > budget:
        raise MemoryBudgetError(
            f"{who}: contraction at width {plan.width:.1f} (largest tensor "
            f"{plan.largest} entries, {len(plan.steps)} steps) would hold "
            f"{need / 1e9:.3g} GB, above the memory budget of {budget / 1e9:.3g} GB; "
            f"raise memory_budget, or use an approximate method (sample)",
            int(round(plan.width)),
            plan.largest,
            need,
            budget,
        )
    return need


def contract_tables(
    graph: FactorGraph | None,
    tables: LogTables,
    memory_budget: int,
    plan: ContractionPlan | None = None,
) -> ContractedMarginals:
    """log Z and the marginals of every unobserved variable of ``tables`` (exact)."""
    t0 = time.perf_counter()
    plan = plan_of_tables(graph, tables) if plan is None else plan
    need = _check("marginals", plan, memory_budget, True)
    t1 = time.perf_counter()
    leaves, arrays, constant = _network(tables, graph)
    with kernel_scope(_threaded(plan)):
        result = contract_marginals(plan, arrays)
    observed = tables.observed_set
    probs: list[np.ndarray | None] = []
    for v, size in enumerate(tables.sizes):
        if v in observed:
            probs.append(None)
        elif result.log_marginals[v] is None:
            probs.append(np.full(size, 1.0 / size))
        else:
            p = np.exp(result.log_marginals[v])
            probs.append(p / p.sum())
    stats = _stats(plan, need, t0, t1, result)
    return ContractedMarginals(result.log_z + constant, tuple(probs), stats)


def log_z_of_tables(
    graph: FactorGraph | None,
    tables: LogTables,
    memory_budget: int,
    plan: ContractionPlan | None = None,
) -> tuple[float, dict]:
    """log Z of ``tables`` (nats; ``-inf`` when zero) and the contraction's stats."""
    t0 = time.perf_counter()
    plan = plan_of_tables(graph, tables) if plan is None else plan
    need = _check("log_partition", plan, memory_budget, False)
    t1 = time.perf_counter()
    _, arrays, constant = _network(tables, graph)
    with kernel_scope(_threaded(plan)):
        result = contract_log_z(plan, arrays)
    return result.log_z + constant, _stats(plan, need, t0, t1, result)


def map_of_tables(
    graph: FactorGraph | None,
    tables: LogTables,
    memory_budget: int,
    plan: ContractionPlan | None = None,
) -> tuple[float, np.ndarray, dict]:
    """The MAP log value (nats, Σ of every table) and its value indices ``(n,)`` over all
    variables (observed ones at their values), by max-product contraction."""
    t0 = time.perf_counter()
    plan = plan_of_tables(graph, tables) if plan is None else plan
    need = _check("map", plan, memory_budget, False)
    t1 = time.perf_counter()
    _, arrays, constant = _network(tables, graph)
    with kernel_scope(_threaded(plan)):
        result = contract_map(plan, arrays)
    indices = tables.full_indices(np.array(result.assignment, dtype=np.intp))[0]
    stats = {
        "optimiser": plan.optimiser,
        "searches": list(plan.searches),
        "width": plan.width,
        "largest_table": plan.largest,
        "bytes_bound": need,
        "plan_ms": (t1 - t0) * 1e3,
        "contract_ms": (time.perf_counter() - t1) * 1e3,
    }
    return result.log_value + constant, indices, stats


def _stats(plan: ContractionPlan, need: int, t0: float, t1: float, result) -> dict[str, Any]:
    return {
        "optimiser": plan.optimiser,
        "searches": list(plan.searches),
        "width": plan.width,
        "largest_table": plan.largest,
        "steps": len(plan.steps),
        "bytes_bound": need,
        "linear_steps": result.linear_steps,
        "log_steps": result.log_steps,
        "rescaled_steps": result.rescaled_steps,
        "plan_ms": (t1 - t0) * 1e3,
        "contract_ms": (time.perf_counter() - t1) * 1e3,
    }
