"""A contraction tree for a network of tables: which pairs to contract, in which order.

Sum-product (log Z, marginals) and max-product (MAP) over a factor graph are the
contraction of a tensor network to a scalar: one tensor per table, one index per
variable (a variable in many tables is a hyper-index). The cost is set by the order of
the pairwise contractions. :func:`plan_contraction` compares three searches: opt_einsum's
greedy algorithm (its ``ssa_greedy_optimize``, given integer indices so that its set
iteration, and so its path, is the same in every process), the same greedy randomised
by a seeded Boltzmann choice among the cheapest candidate pairs (as many runs as their
estimated cost stays below the best tree's estimated contraction time), and the tree of
the min-fill elimination order (each eliminated variable's tables contracted smallest
first). The tree with the least estimated time (``work``: multiply-adds plus a cost per
entry written) wins, subject to the memory its intermediates need.

The tree is plain data (no arrays): ``leaves`` (each table's axes), ``steps`` (pairs of
node ids in SSA form: node ``len(leaves) + s`` is the result of step ``s``) with each
step's kept axes. An index is summed out of a step as soon as no other live tensor holds
it, so the last step's result is a scalar (or the plan has no steps when there is at most
one tensor).
"""

from __future__ import annotations

import heapq
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pgm.orders import min_fill_order

__all__ = ["ContractionPlan", "Step", "plan_contraction", "plan_from_ssa"]

# random-greedy tries this many randomised greedy paths when the network is small
# enough for it to finish in well under a second (opt_einsum's cost is ~ tensors² each)
_RANDOM_GREEDY_TRIES = 32
_ENTRY_COST = 500
# seconds per unit of ``work``, and per unit of Σ_v deg(v)² (deg: the tables holding v,
# which sets how many candidate pairs a greedy run weighs) of one randomised greedy run,
# both measured on the development machine: the randomised runs stop when they would
# cost more than the contraction time they could save
_SECONDS_PER_WORK = 4e-11
_SECONDS_PER_TRIAL_PAIR = 3e-5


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
    """

    sizes: tuple[int, ...]
    leaves: tuple[tuple[int, ...], ...]
    steps: tuple[Step, ...]
    optimiser: str
    work: int
    largest: int
    total_entries: int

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


def _min_fill_pairs(sizes: Sequence[int], leaves: Sequence[Sequence[int]]) -> list[tuple[int, int]]:
    """SSA pairs contracting, for each variable in min-fill order, the tensors holding it
    (the two smallest first)."""
    nodes_vars = sorted({a for leaf in leaves for a in leaf})
    order = min_fill_order(len(sizes), leaves, nodes_vars)
    live: list[tuple[int, frozenset[int]]] = [(i, frozenset(leaf)) for i, leaf in enumerate(leaves)]
    next_id = len(leaves)
    pairs: list[tuple[int, int]] = []
    for v in order:
        bucket = [item for item in live if v in item[1]]
        if len(bucket) < 2:
            continue
        live = [item for item in live if v not in item[1]]
        while len(bucket) > 1:
            bucket.sort(key=lambda item: (_entries(sizes, item[1]), item[0]))
            (i, a), (j, b) = bucket[0], bucket[1]
            pairs.append((i, j))
            bucket = [(next_id, a | b), *bucket[2:]]
            next_id += 1
        live.append(bucket[0])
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


def _greedy_pairs(
    sizes: Sequence[int], leaves: Sequence[Sequence[int]], chooser=None
) -> list[tuple[int, int]]:
    """opt_einsum's greedy contraction (its SSA form), over integer indices: integer
    hashing keeps its set iteration, and so the path, the same in every process."""
    from opt_einsum.paths import ssa_greedy_optimize

    inputs = [frozenset(leaf) for leaf in leaves]
    size_dict = {a: int(sizes[a]) for leaf in leaves for a in leaf}
    path = ssa_greedy_optimize(
        inputs, frozenset(), size_dict, choose_fn=chooser, cost_fn="memory-removed"
    )
    return [tuple(p) for p in path if len(p) == 2]


def plan_contraction(
    sizes: Sequence[int],
    leaves: Sequence[Sequence[int]],
    *,
    max_entries: int | None = None,
    trials: int = _RANDOM_GREEDY_TRIES,
    seed: int = 0,
) -> ContractionPlan:
    """The cheapest contraction tree found (module doc): min-fill, opt_einsum's greedy,
    and up to ``trials`` randomised greedy runs (seeded).

    A tree whose largest tensor exceeds ``max_entries`` loses to any that fits; among
    those that fit (or, if none does, among all) the least ``work`` wins, then the
    smaller ``total_entries``. The randomised runs are as many as pay for themselves:
    their estimated time stays below the best tree's estimated contraction time (both
    from the structure alone), so an easy network is planned in milliseconds and the
    choice is deterministic for a given ``seed``.
    """
    leaves = [tuple(leaf) for leaf in leaves]
    if len(leaves) <= 1:
        return plan_from_ssa(sizes, leaves, [], "trivial")

    def key(p: ContractionPlan):
        over = max_entries is not None and p.largest > max_entries
        return (over, p.work, p.total_entries)

    best = min(
        (
            plan_from_ssa(sizes, leaves, _min_fill_pairs(sizes, leaves), "min-fill"),
            plan_from_ssa(sizes, leaves, _greedy_pairs(sizes, leaves), "greedy"),
        ),
        key=key,
    )
    rng = np.random.default_rng(seed)
    degree = Counter(a for leaf in leaves for a in leaf)
    trial_s = _SECONDS_PER_TRIAL_PAIR * sum(d * d for d in degree.values())
    done = 0
    while done < trials:
        if (done + 1) * trial_s > best.work * _SECONDS_PER_WORK:
            break
        done += 1
        chooser = _SeededChooser(rng, temperature=float(rng.choice([0.01, 0.03, 0.1, 0.3])))
        plan = plan_from_ssa(sizes, leaves, _greedy_pairs(sizes, leaves, chooser), "random-greedy")
        if key(plan) < key(best):
            best = plan
    return best
