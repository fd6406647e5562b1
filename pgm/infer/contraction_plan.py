"""A contraction tree for a network of tables: which pairs to contract, in which order.

Sum-product (log Z, marginals) and max-product (MAP) over a factor graph are the
contraction of a tensor network to a scalar: one tensor per table, one index per
variable (a variable in many tables is a hyper-index). The cost is set by the order of
the pairwise contractions. :func:`plan_contraction` runs up to four searches, cheapest
first: the trees of the min-fill elimination order and, where the domains differ in
size, of the weighted min-fill order (each fill-in edge counting the product of its two
domain sizes; on CSP_13 it halves the work of the plain one), each eliminated
variable's tables contracted smallest first; opt_einsum's greedy algorithm (its
``ssa_greedy_optimize``, given integer indices so that its set iteration, and so its
path, is the same in every process); and the same greedy randomised by a seeded
Boltzmann choice among the cheapest
candidate pairs. The tree with the least estimated time (``work``: multiply-adds plus a
cost per entry written) wins, subject to the memory its intermediates need.

**Planning budget.** A search after the min-fill trees runs only while its estimated time
stays below a quarter of the best tree's estimated contraction time so far
(``_PLANNING_SHARE``), every estimate from the structure alone (so
the tree is the same on every machine for a given seed): greedy is priced by Σ_v deg(v)²
(the candidate pairs it will weigh), each randomised run by the candidate pairs the plain
greedy actually weighed. A network whose min-fill tree contracts faster than a greedy
search would run is planned by min-fill alone; a hard one gets every search it can use.

The tree is plain data (no arrays): ``leaves`` (each table's axes), ``steps`` (pairs of
node ids in SSA form: node ``len(leaves) + s`` is the result of step ``s``) with each
step's kept axes. An index is summed out of a step as soon as no other live tensor holds
it, so the last step's result is a scalar (or the plan has no steps when there is at most
one tensor).
"""

from __future__ import annotations

import heapq
import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pgm.orders import min_fill_order

__all__ = ["ContractionPlan", "Step", "estimated_seconds", "plan_contraction", "plan_from_ssa"]

# random-greedy tries this many randomised greedy paths when the network is small
# enough for it to finish in well under a second (opt_einsum's cost is ~ tensors² each)
_RANDOM_GREEDY_TRIES = 32
_ENTRY_COST = 500
# the planning budget's prices (module doc), measured side by side on the development
# machine (2 cores, under load; their ratios are what matter): seconds per unit of
# ``work`` and per contraction step (the Python around each product, which dominates
# small networks) of the forward pass; per unit of Σ_v deg(v)² (deg: the tables holding
# v, which sets the candidate pairs greedy weighs) of one plain greedy search; per
# candidate pair that greedy weighed, of one randomised greedy run (its Python chooser
# costs about twice opt_einsum's own)
_SECONDS_PER_WORK = 4e-11
_SECONDS_PER_STEP = 1.5e-5
_SECONDS_PER_TRIAL_PAIR = 1e-5
_SECONDS_PER_CANDIDATE = 1.5e-5
# the share of the best tree's estimated contraction time that the searches after
# min-fill may spend: chosen on the committed MAR subset (tests/data/uai2014/MAR, the
# development set; shares 1, 0.5, 0.25 and 0.1 interleaved per problem, two rounds,
# solve time summed): 0.25 kept every tree that 1.0 found but on linkage_16 (greedy's
# instead of a randomised one) and cut the planning of DBN_12 from 1.19 to 0.15 s
# (docs/pgm.md, "The planning share"); 0.1 lost Grids_11's tree
_PLANNING_SHARE = 0.25


@dataclass(frozen=True)
class Step:
    """One pairwise contraction: nodes ``left`` and ``right`` into a node over ``axes``.

    ``union`` is the number of entries of the joint index set of the two (after their
    private indices are summed out): the step's work, in multiply-adds.
    """

    left: int
    right: int
    axes: tuple[int, ...]
    union: int


@dataclass(frozen=True)
class ContractionPlan:
    """A contraction tree over ``leaves`` (see the module doc).

    | field        | meaning                                                        |
    |--------------|----------------------------------------------------------------|
    | sizes        | domain size per variable index                                 |
    | leaves       | per leaf tensor: its axes (variable indices)                   |
    | steps        | the pairwise contractions, in order                            |
    | optimiser    | which search produced it (``"greedy"``, ``"random-greedy"``,   |
    |              | ``"min-fill"``)                                                |
    | work         | Σ steps: multiply-adds + 500 × entries written (a time proxy)   |
    | largest      | entries of the largest tensor built (or leaf, if larger)        |
    | total_entries| Σ entries of every intermediate (what the marginals pass keeps) |
    | width        | log2 of ``largest`` (the tree's contraction width)             |
    | searches     | the searches made to find it: ``("min-fill",)``, ``("min-fill", |
    |              | "greedy")``, or with ``"random-greedy×k"`` for k randomised runs |
    """

    sizes: tuple[int, ...]
    leaves: tuple[tuple[int, ...], ...]
    steps: tuple[Step, ...]
    optimiser: str
    work: int
    largest: int
    total_entries: int
    searches: tuple[str, ...] = ()

    @property
    def width(self) -> float:
        return math.log2(max(self.largest, 1))

    def node_axes(self, node: int) -> tuple[int, ...]:
        """The axes of leaf or step result ``node``."""
        n = len(self.leaves)
        return self.leaves[node] if node < n else self.steps[node - n].axes


def _entries(sizes: Sequence[int], axes) -> int:
    out = 1
    for a in axes:
        out *= sizes[a]
    return out


def plan_from_ssa(
    sizes: Sequence[int],
    leaves: Sequence[Sequence[int]],
    pairs: Sequence[Sequence[int]],
    optimiser: str,
) -> ContractionPlan:
    """The tree of an SSA ``pairs`` list (node ids: leaves first, then each pair's result).
    Whatever the pairs leave unjoined (disconnected parts) is joined smallest first."""
    sizes = tuple(int(s) for s in sizes)
    leaves = tuple(tuple(int(a) for a in leaf) for leaf in leaves)
    axes_of: list[tuple[int, ...]] = list(leaves)
    live = set(range(len(leaves)))
    count = Counter(a for leaf in leaves for a in set(leaf))
    steps: list[Step] = []
    largest = max([_entries(sizes, leaf) for leaf in leaves] + [1])
    total = 0
    work = 0

    def contract(x: int, y: int) -> int:
        nonlocal largest, total, work
        ax, ay = set(axes_of[x]), set(axes_of[y])
        for a in ax:
            count[a] -= 1
        for a in ay:
            count[a] -= 1
        # an index stays when a tensor other than x and y still holds it
        keep_x = {a for a in ax if a in ay or count[a] > 0}
        keep_y = {a for a in ay if a in ax or count[a] > 0}
        union = keep_x | keep_y
        out = tuple(sorted(a for a in union if count[a] > 0))
        for a in out:
            count[a] += 1
        size = _entries(sizes, out)
        u = _entries(sizes, union)
        steps.append(Step(x, y, out, u))
        axes_of.append(out)
        largest = max(largest, size)
        total += size
        # the matmul's multiply-adds plus the passes over its result (scaling, layout):
        # on the development machine a result entry costs about as much as 500 flops
        work += u + _ENTRY_COST * size
        live.discard(x)
        live.discard(y)
        live.add(len(axes_of) - 1)
        return len(axes_of) - 1

    for x, y in pairs:
        contract(int(x), int(y))
    while len(live) > 1:  # disconnected parts: scalars (or small tensors) joined smallest first
        a, b = sorted(live, key=lambda i: (_entries(sizes, axes_of[i]), i))[:2]
        contract(a, b)
    return ContractionPlan(sizes, leaves, tuple(steps), optimiser, work, largest, total)


def _min_fill_pairs(
    sizes: Sequence[int], leaves: Sequence[Sequence[int]], weighted: bool = False
) -> list[tuple[int, int]]:
    """SSA pairs contracting, for each variable in min-fill order (weighted by the domain
    sizes when ``weighted``), the tensors holding it (the two smallest first)."""
    nodes_vars = sorted({a for leaf in leaves for a in leaf})
    order = min_fill_order(len(sizes), leaves, nodes_vars, sizes if weighted else None)
    # which live tensors hold each variable: a bucket is found without scanning them all
    axes_of: dict[int, frozenset[int]] = {i: frozenset(leaf) for i, leaf in enumerate(leaves)}
    holders: dict[int, set[int]] = {}
    for i, axes in axes_of.items():
        for a in axes:
            holders.setdefault(a, set()).add(i)
    next_id = len(leaves)
    pairs: list[tuple[int, int]] = []
    for v in order:
        ids = sorted(holders.get(v, ()))
        if len(ids) < 2:
            continue
        bucket = [(_entries(sizes, axes_of[i]), i) for i in ids]
        heapq.heapify(bucket)
        for i in ids:
            for a in axes_of[i]:
                holders[a].discard(i)
        while len(bucket) > 1:
            (_, i), (_, j) = heapq.heappop(bucket), heapq.heappop(bucket)
            pairs.append((i, j))
            axes_of[next_id] = axes_of.pop(i) | axes_of.pop(j)
            heapq.heappush(bucket, (_entries(sizes, axes_of[next_id]), next_id))
            next_id += 1
        last = bucket[0][1]
        for a in axes_of[last]:
            holders[a].add(last)
    return pairs


class _SeededChooser:
    """opt_einsum's greedy, randomised: among the ``nbranch`` cheapest candidate pairs,
    one drawn with Boltzmann weights exp(−(c − c_min) / (T·|c_min|)), from a seeded numpy
    Generator (opt_einsum's own random-greedy draws from Python's global RNG)."""

    def __init__(self, rng: np.random.Generator, temperature: float, nbranch: int = 8) -> None:
        self.rng = rng
        self.temperature = temperature
        self.nbranch = nbranch

    def __call__(self, queue, remaining):
        choices = []
        while queue and len(choices) < self.nbranch:
            item = heapq.heappop(queue)
            if item[1] in remaining and item[2] in remaining:
                choices.append(item)
        if not choices:
            return None
        if len(choices) == 1:
            return choices[0]
        costs = np.array([c[0][0] for c in choices], dtype=np.float64)
        scale = self.temperature * max(1.0, abs(costs[0]))
        weights = np.exp(-(costs - costs[0]) / scale)
        pick = int(self.rng.choice(len(choices), p=weights / weights.sum()))
        chosen = choices.pop(pick)
        for other in choices:
            heapq.heappush(queue, other)
        return chosen


class _OutOfTime(Exception):
    """A search passed the planner's wall-clock stop (its tree is discarded)."""


class _CountedCost:
    """opt_einsum's "memory-removed" candidate cost (size of the result minus the sizes
    of the inputs), counting its calls: a greedy run's time is about proportional to the
    candidates it weighs, so the count prices the randomised runs that follow it. With a
    ``deadline`` (a ``time.perf_counter`` value) it reads the clock every 1,024 calls and
    raises :class:`_OutOfTime` past it, which stops the search mid-run."""

    def __init__(self, deadline: float | None = None) -> None:
        self.calls = 0
        self.deadline = deadline

    def __call__(self, size12, size1, size2, k12, k1, k2):
        self.calls += 1
        if self.deadline is not None and not self.calls & 1023:
            if time.perf_counter() > self.deadline:
                raise _OutOfTime
        return size12 - size1 - size2


def _greedy_pairs(
    sizes: Sequence[int], leaves: Sequence[Sequence[int]], chooser=None, cost=None
) -> list[tuple[int, int]]:
    """opt_einsum's greedy contraction (its SSA form), over integer indices: integer
    hashing keeps its set iteration, and so the path, the same in every process."""
    from opt_einsum.paths import ssa_greedy_optimize

    inputs = [frozenset(leaf) for leaf in leaves]
    size_dict = {a: int(sizes[a]) for leaf in leaves for a in leaf}
    path = ssa_greedy_optimize(
        inputs, frozenset(), size_dict, choose_fn=chooser, cost_fn=cost or "memory-removed"
    )
    return [tuple(p) for p in path if len(p) == 2]


def estimated_seconds(plan: ContractionPlan) -> float:
    """The estimated contraction time of ``plan`` (its forward pass), seconds: a price
    from the structure alone (the module's constants), the same on every machine."""
    return plan.work * _SECONDS_PER_WORK + len(plan.steps) * _SECONDS_PER_STEP


def plan_contraction(
    sizes: Sequence[int],
    leaves: Sequence[Sequence[int]],
    *,
    max_entries: int | None = None,
    trials: int = _RANDOM_GREEDY_TRIES,
    seed: int = 0,
    search_budget: float | None = None,
    search_seconds: float | None = None,
) -> ContractionPlan:
    """The cheapest contraction tree found (module doc): min-fill, then opt_einsum's
    greedy, then up to ``trials`` randomised greedy runs (seeded), each search made only
    while it pays for itself.

    A tree whose largest tensor exceeds ``max_entries`` loses to any that fits; among
    those that fit (or, if none does, among all) the least ``work`` wins, then the
    smaller ``total_entries``. The planning budget is a quarter of the best tree's
    estimated contraction time: greedy runs when its estimated search time (from the structure:
    Σ over variables of their tables squared) is below it, and the randomised runs, each
    priced by the candidate pairs the plain greedy weighed, as long as their summed
    estimated time stays below it. Every estimate comes from the structure alone, so an
    easy network is planned in milliseconds, a hard one gets the search it can use, and
    the choice is deterministic for a given ``seed``. A tree beyond ``max_entries``
    makes every search run (the budget is then the memory, not the time).
    ``search_budget`` (seconds, priced the same way) caps the planning budget whatever
    the trees' estimates: a network whose trees are all expensive is then planned in
    bounded time (``uai_task``'s ``method="auto"`` uses it to decide quickly).

    ``search_seconds`` is a wall-clock stop for the searches after the min-fill trees,
    counted from the call: a search still running at the stop is abandoned (greedy reads
    the clock every 1,024 candidate pairs) and none starts after it. The searches run in
    a fixed order from a fixed seed, so the clock only ever drops a *suffix* of them:
    the tree is the best of the first k searches, and only k (in ``searches``, which
    then ends with ``"clock-stop"``) depends on the machine and its load. The min-fill
    trees always run (they are the fallback), so planning can exceed the stop by their
    time.
    """
    started = time.perf_counter()
    deadline = None if search_seconds is None else started + search_seconds
    leaves = [tuple(leaf) for leaf in leaves]
    if len(leaves) <= 1:
        return plan_from_ssa(sizes, leaves, [], "trivial")

    def key(p: ContractionPlan):
        over = max_entries is not None and p.largest > max_entries
        return (over, p.work, p.total_entries)

    def affordable(seconds: float) -> bool:
        if search_budget is not None and seconds > search_budget:
            return False
        over = max_entries is not None and best.largest > max_entries
        return over or seconds <= _PLANNING_SHARE * estimated_seconds(best)

    best = plan_from_ssa(sizes, leaves, _min_fill_pairs(sizes, leaves), "min-fill")
    first: tuple[str, ...] = ("min-fill",)
    if len({sizes[a] for leaf in leaves for a in leaf}) > 1:  # equal domains: the same order
        weighted = plan_from_ssa(
            sizes, leaves, _min_fill_pairs(sizes, leaves, weighted=True), "weighted-min-fill"
        )
        best = min((best, weighted), key=key)
        first = ("min-fill", "weighted-min-fill")
    degree = Counter(a for leaf in leaves for a in leaf)
    if not affordable(_SECONDS_PER_TRIAL_PAIR * sum(d * d for d in degree.values())):
        return replace(best, searches=first)

    def late() -> bool:
        return deadline is not None and time.perf_counter() > deadline

    if late():
        return replace(best, searches=(*first, "clock-stop"))
    counted = _CountedCost(deadline)
    try:
        pairs = _greedy_pairs(sizes, leaves, cost=counted)
    except _OutOfTime:
        return replace(best, searches=(*first, "clock-stop"))
    plan = plan_from_ssa(sizes, leaves, pairs, "greedy")
    best = min((best, plan), key=key)
    trial_s = _SECONDS_PER_CANDIDATE * max(1, counted.calls)
    rng = np.random.default_rng(seed)
    done = 0
    stopped = False
    while done < trials and affordable((done + 1) * trial_s):
        if late():
            stopped = True
            break
        chooser = _SeededChooser(rng, temperature=float(rng.choice([0.01, 0.03, 0.1, 0.3])))
        try:
            pairs = _greedy_pairs(sizes, leaves, chooser, _CountedCost(deadline))
        except _OutOfTime:
            stopped = True
            break
        done += 1
        plan = plan_from_ssa(sizes, leaves, pairs, "random-greedy")
        if key(plan) < key(best):
            best = plan
    searched = (*first, "greedy") + ((f"random-greedy×{done}",) if done else ())
    return replace(best, searches=searched + (("clock-stop",) if stopped else ()))
