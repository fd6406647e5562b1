"""The cost of a variable elimination, computed before it runs, and the memory budget.

:func:`elimination_cost` replays the elimination on the tables' scopes only (sets of
variable indices and list lengths, no arrays): per bucket the clique (the union of its
scopes), whose table has Π(domain sizes) entries times the length of its k-best lists
(sum-product: ``marginals``, ``log_partition``, ``sample``). The k-best max-product of
``exact`` is costed by its own plan (:func:`pgm.infer.kbest_plan.plan_kbest`), which adds
up every array it holds at once; :func:`check_plan` checks it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pgm.errors import MemoryBudgetError
from pgm.graph import FactorGraph
from pgm.infer.kbest_plan import KBestPlan
from pgm.tables import LogTables

__all__ = [
    "DEFAULT_MEMORY_BUDGET",
    "EliminationCost",
    "check_budget",
    "check_plan",
    "elimination_cost",
    "out_of_memory",
]

DEFAULT_MEMORY_BUDGET = 2_000_000_000
"""Bytes the largest table of an elimination may take (2 GB)."""

BYTES_PER_ENTRY = 8  # float64


@dataclass(frozen=True)
class EliminationCost:
    """What an elimination along one order builds.

    | field         | meaning                                                         |
    |---------------|-----------------------------------------------------------------|
    | induced_width | largest clique (bucket scope union) size minus one              |
    | largest_table | entries of the largest table built (clique states × list length)|
    | bytes_needed  | ``8 × largest_table`` (one float64 array)                       |
    """

    induced_width: int
    largest_table: int

    @property
    def bytes_needed(self) -> int:
        return BYTES_PER_ENTRY * self.largest_table


def elimination_cost(tables: LogTables, order: tuple[int, ...], k: int = 1) -> EliminationCost:
    """Induced width and largest table of eliminating ``order`` with k-best lists of ``k``.

    ``k = 1`` is sum-product or max-product; a k-best list is never longer than the
    number of assignments below it, so small subtrees keep short lists.
    """
    sizes = tables.sizes
    live: list[tuple[frozenset[int], int]] = [(frozenset(a), 1) for a in tables.axes]
    width, largest = 0, 1
    for axes in tables.axes:
        largest = max(largest, math.prod(sizes[a] for a in axes))
    for v in order:
        bucket = [item for item in live if v in item[0]]
        live = [item for item in live if v not in item[0]]
        clique = frozenset({v}).union(*(s for s, _ in bucket))
        length = min(k, math.prod(n for _, n in bucket))
        states = math.prod(sizes[a] for a in clique)
        width = max(width, len(clique) - 1)
        largest = max(largest, states * length)
        live.append((clique - {v}, min(k, length * sizes[v])))
    return EliminationCost(width, largest)


def check_budget(
    who: str,
    tables: LogTables,
    order: tuple[int, ...],
    k: int,
    budget: int,
    graph: FactorGraph | None = None,
) -> EliminationCost:
    """The cost, or :class:`MemoryBudgetError` if its largest table exceeds ``budget`` bytes.

    With ``graph`` (whose tables these are) the cost is cached on it per observed set,
    order and ``k``: it depends on the structure only.
    """
    if graph is None:
        cost = elimination_cost(tables, order, k)
    else:
        key = ("cost", tables.observed_set, order, k)
        cost = graph.memo(key, lambda: elimination_cost(tables, order, k))
    if cost.bytes_needed > budget:
        raise MemoryBudgetError(
            f"{who}: elimination at induced width {cost.induced_width} would build a table "
            f"of {cost.largest_table} entries ({_gb(cost.bytes_needed)}), above the memory "
            f"budget of {_gb(budget)}; use the 'beam' backend (approximate MAP) or 'sample' "
            f"(Gibbs sampling beyond the budget; for marginals: method='sample') instead, "
            f"or raise memory_budget",
            cost.induced_width,
            cost.largest_table,
            cost.bytes_needed,
            budget,
        )
    return cost


def check_plan(who: str, plan: KBestPlan, budget: int) -> KBestPlan:
    """``plan``, or :class:`MemoryBudgetError` if what it holds at once (the scores of the
    live messages, the back-pointer codes kept and one block's temporaries, all counted
    in bytes of their own types) exceeds ``budget`` bytes."""
    if plan.peak_bytes > budget:
        raise MemoryBudgetError(
            f"{who}: elimination at induced width {plan.induced_width} would hold "
            f"{_gb(plan.peak_bytes)} at once (largest table {plan.largest_table} entries), "
            f"above the memory budget of {_gb(budget)}; use the 'beam' backend (approximate "
            f"MAP) or 'sample' (Gibbs sampling beyond the budget) instead, ask for a smaller "
            f"top_k, or raise memory_budget",
            plan.induced_width,
            plan.largest_table,
            plan.peak_bytes,
            budget,
        )
    return plan


def out_of_memory(who: str, cost: EliminationCost | KBestPlan, budget: int) -> MemoryBudgetError:
    """The error for an elimination the machine could not hold although it fits the budget
    (the machine has less free memory than the budget; for marginals also: the budget
    counts one table, while the downward pass keeps every clique table). Never a bare
    MemoryError (issue 14)."""
    return MemoryBudgetError(
        f"{who}: elimination at induced width {cost.induced_width} (largest table "
        f"{cost.largest_table} entries, {_gb(cost.bytes_needed)}) ran out of memory while "
        f"its intermediate tables were held together; use the 'beam' backend (approximate "
        f"MAP) or 'sample' instead, ask for a smaller top_k, or lower memory_budget so it "
        f"is refused before it starts",
        cost.induced_width,
        cost.largest_table,
        cost.bytes_needed,
        budget,
    )


def _gb(n: int) -> str:
    return f"{n / 1e9:.3g} GB"
