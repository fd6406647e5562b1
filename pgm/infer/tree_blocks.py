"""Local search for MAP by exact re-optimisation of random tree blocks given the rest.

One move: draw a random order of the variables and grow a block ``S`` greedily, adding
a variable when the factor graph restricted to ``S`` stays a forest (the bipartite graph
of ``S``'s variables and the factors that hold two or more of them has no cycle: checked
by union-find over variables and factors, so a factor of any arity may join the block).
With every variable outside ``S`` held at its current value, the tables restricted to
``S`` form a forest, whose best assignment max-product dynamic programming finds
exactly (leaves to roots, then decoding roots to leaves; ties to the smallest index).
The move replaces ``x`` on ``S`` by it, so the total log-potential **never decreases**;
on a grid a block holds about 60 % of the variables (the same idea as ICM, with a
block of a thousand variables instead of one).

Moves repeat with fresh random blocks (a ``numpy`` Generator from ``seed``: the same seed
gives the same moves) until ``rounds`` moves, ``time_limit`` seconds, or ``patience``
moves in a row without a strict improvement. The result reports the moves run, the
best value after each and why it stopped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pgm.errors import SpecError
from pgm.infer.loopy_bp import merge_subsumed
from pgm.tables import LogTables

__all__ = [
    "FIT_MOVES",
    "SearchResult",
    "check_search_options",
    "tree_block_anneal",
    "tree_block_search",
]

FIT_MOVES = 5
"""With a time limit, the block moves run before the cooling is refitted (then after
every move, to the time left at the rate so far)."""


@dataclass(frozen=True, eq=False)
class SearchResult:
    """What the local search reached.

    | field      | type          | meaning                                               |
    |------------|---------------|-------------------------------------------------------|
    | assignment | (n,) int      | the best assignment (value indices)                   |
    | log_value  | float         | its total log-potential (nats; ``tables.score``)      |
    | rounds     | int           | block moves run                                       |
    | stopped    | str           | ``"rounds"``, ``"time"``, ``"patience"`` or ``"trivial"``|
    | history    | tuple[float]  | the value after each move                             |
    | block_mean | float         | mean share of the free variables in a block           |
    """

    assignment: np.ndarray
    log_value: float
    rounds: int
    stopped: str
    history: tuple[float, ...]
    block_mean: float


def check_search_options(rounds: object, patience: object, seed: object, where: str) -> None:
    """Clear errors for the search's options (``where`` names the caller)."""
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 0:
        raise SpecError(f"{where}: rounds must be a non-negative integer, got {rounds!r}")
    if isinstance(patience, bool) or not isinstance(patience, int) or patience < 1:
        raise SpecError(f"{where}: patience must be a positive integer, got {patience!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SpecError(f"{where}: seed must be a non-negative integer, got {seed!r}")


class _Find:
    """Union-find over variables ``0..n-1`` and factors ``n..``, path halving."""

    def __init__(self, size: int) -> None:
        self.parent = list(range(size))

    def find(self, a: int) -> int:
        p = self.parent
        while p[a] != a:
            p[a] = p[p[a]]
            a = p[a]
        return a


def _grow(free: np.ndarray, var_factors: list[list[int]], n: int, n_f: int, rng) -> np.ndarray:
    """A random block whose restricted factor graph is a forest (bool mask over vars)."""
    uf = _Find(n + n_f)
    parent, find = uf.parent, uf.find
    in_s = np.zeros(n, dtype=bool)
    for v in rng.permutation(free).tolist():
        roots = [find(n + f) for f in var_factors[v]]
        if len(set(roots)) < len(roots):
            continue  # two of v's factors are already joined through the block: a cycle
        in_s[v] = True
        for r in roots:
            parent[r] = v
    return in_s


def _optimise(
    axes: list[tuple[int, ...]],
    tabs: list[np.ndarray],
    var_factors: list[list[int]],
    sizes: tuple[int, ...],
    in_s: np.ndarray,
    x: np.ndarray,
    temp: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """``x`` with the block's variables set to their best values given the rest, or at
    ``temp`` > 0 (nats) drawn from their joint conditional ``∝ exp(θ / temp)`` (the
    same dynamic programming with log-sum-exp for max, sampled roots to leaves)."""
    block = np.flatnonzero(in_s).tolist()
    h = {v: np.zeros(sizes[v]) for v in block}
    local: dict[int, tuple[tuple[int, ...], np.ndarray]] = {}  # factor -> members, table
    for f in {f for v in block for f in var_factors[v]}:
        members = tuple(a for a in axes[f] if in_s[a])
        t = tabs[f]
        if len(members) < len(axes[f]):
            t = t[tuple(slice(None) if in_s[a] else x[a] for a in axes[f])]
        if len(members) == 1:
            h[members[0]] = h[members[0]] + t
        else:
            local[f] = (members, t)
    # breadth-first over each tree of the forest: (factor, parent variable), in order
    order: list[tuple[int, int]] = []
    roots: list[int] = []
    seen_v: set[int] = set()
    seen_f: set[int] = set()
    for r in block:
        if r in seen_v:
            continue
        roots.append(r)
        seen_v.add(r)
        queue = [r]
        while queue:
            v = queue.pop()
            for f in var_factors[v]:
                if f in local and f not in seen_f:
                    seen_f.add(f)
                    order.append((f, v))
                    for c in local[f][0]:
                        if c != v:
                            seen_v.add(c)
                            queue.append(c)
    kept: list[tuple[int, int, np.ndarray]] = []
    for f, p in reversed(order):  # leaves first: every child's h is complete
        members, t = local[f]
        r = len(members)
        total = t
        for j, c in enumerate(members):
            if c != p:
                shape = [1] * r
                shape[j] = sizes[c]
                total = total + h[c].reshape(shape)
        jp = members.index(p)
        drop = tuple(k for k in range(r) if k != jp)
        if temp > 0.0:
            top = total.max(axis=drop, keepdims=True)
            up = np.log(np.exp((total - top) / temp).sum(axis=drop)) * temp
            h[p] = h[p] + up + top.reshape(-1)
        else:
            h[p] = h[p] + total.max(axis=drop)
        kept.append((f, jp, total))
    out = x.copy()
    for r in roots:
        out[r] = _pick(h[r], temp, rng)
    for f, jp, total in reversed(kept):  # roots first
        members = local[f][0]
        sub = np.take(total, out[members[jp]], axis=jp)
        kids = [c for c in members if c != members[jp]]
        for c, i in zip(kids, np.unravel_index(_pick(sub.ravel(), temp, rng), sub.shape)):
            out[c] = int(i)
    return out


def _pick(values: np.ndarray, temp: float, rng: np.random.Generator | None) -> int:
    """The argmax of ``values`` (ties: the first), or at ``temp`` > 0 a draw from
    ``softmax(values / temp)``."""
    if temp <= 0.0:
        return int(np.argmax(values))
    w = np.exp((values - values.max()) / temp)
    return int(
        np.searchsorted(np.cumsum(w), rng.random() * w.sum(), side="right").clip(0, values.size - 1)
    )


def _prepare(tables: LogTables):
    """Merged tables as float arrays, each variable's factors, the free variables."""
    work = merge_subsumed(tables)
    sizes = work.sizes
    axes = list(work.axes)
    tabs = [np.asarray(t, dtype=np.float64) for t in work.tables]
    var_factors: list[list[int]] = [[] for _ in range(len(sizes))]
    for f, a in enumerate(axes):
        for v in a:
            var_factors[v].append(f)
    free = np.array([v for v in range(len(sizes)) if sizes[v] > 1], dtype=np.intp)
    return sizes, axes, tabs, var_factors, free


def tree_block_search(
    tables: LogTables,
    x0: np.ndarray,
    *,
    rounds: int = 1000,
    patience: int = 30,
    seed: int = 0,
    time_limit: float | None = None,
) -> SearchResult:
    """Improve ``x0`` by tree-block moves (module doc); never returns a worse value."""
    check_search_options(rounds, patience, seed, "tree_block_search")
    t0 = time.perf_counter()
    sizes, axes, tabs, var_factors, free = _prepare(tables)
    n = len(sizes)
    x = np.array(x0, dtype=np.intp)
    best = float(tables.score(x[None])[0])
    if not free.size:
        return SearchResult(x, best, 0, "trivial", (), 0.0)
    rng = np.random.default_rng(seed)
    history: list[float] = []
    shares: list[float] = []
    stopped, idle, k = "rounds", 0, 0
    while k < rounds:
        k += 1
        in_s = _grow(free, var_factors, n, len(axes), rng)
        shares.append(float(in_s.sum()) / free.size)
        y = _optimise(axes, tabs, var_factors, sizes, in_s, x)
        value = float(tables.score(y[None])[0])
        if value >= best:  # exact on the block: never lower, up to rounding
            idle = 0 if value > best + 1e-12 * max(1.0, abs(best)) else idle + 1
            x, best = y, value
        else:
            idle += 1
        history.append(best)
        if idle >= patience:
            stopped = "patience"
            break
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            stopped = "time"
            break
    return SearchResult(
        x, best, k, stopped, tuple(history), float(np.mean(shares)) if shares else 0.0
    )


def tree_block_anneal(
    tables: LogTables,
    x0: np.ndarray,
    *,
    rounds: int = 1000,
    t_start: float = 1.0,
    t_end: float = 0.05,
    seed: int = 0,
    time_limit: float | None = None,
) -> SearchResult:
    """Tree-block Gibbs moves at a falling temperature (nats, geometric from ``t_start``
    to ``t_end`` over ``rounds`` moves): each move redraws a random tree block from its
    exact joint conditional given the rest (:func:`_optimise` at ``temp`` > 0), so whole
    trees of variables change at once — on tables with hard constraints (floored zeros)
    a single-variable move is mostly pinned, a block's joint draw is not. Returns the
    best state visited (``stopped``: ``"rounds"`` or ``"time"``). With ``time_limit``
    the first moves are timed and the cooling is fitted to it, still ending at
    ``t_end``; the answer then depends on the machine's speed."""
    check_search_options(rounds, 1, seed, "tree_block_anneal")
    for name, value in (("t_start", t_start), ("t_end", t_end)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise SpecError(f"tree_block_anneal: {name} must be a positive number, got {value!r}")
    t0 = time.perf_counter()
    sizes, axes, tabs, var_factors, free = _prepare(tables)
    n = len(sizes)
    x = np.array(x0, dtype=np.intp)
    best_x, best = x, float(tables.score(x[None])[0])
    if not free.size or not rounds:
        return SearchResult(x, best, 0, "trivial" if not free.size else "rounds", (), 0.0)
    rng = np.random.default_rng(seed)
    temps = np.geomspace(t_start, t_end, rounds)
    history: list[float] = []
    shares: list[float] = []
    stopped, k, planned = "rounds", 0, rounds
    while k < planned:
        in_s = _grow(free, var_factors, n, len(axes), rng)
        shares.append(float(in_s.sum()) / free.size)
        x = _optimise(axes, tabs, var_factors, sizes, in_s, x, float(temps[k]), rng)
        k += 1
        value = float(tables.score(x[None])[0])
        if value > best:
            best_x, best = x, value
        history.append(best)
        if time_limit is None:
            continue
        spent = time.perf_counter() - t0
        if spent > time_limit:
            stopped = "time"
            break
        if k >= FIT_MOVES:  # refit the cooling to the time left at the rate so far
            fit = min(rounds, max(k + 1, k + int(0.95 * (time_limit - spent) * k / spent)))
            if fit != planned:
                temps = np.concatenate([temps[:k], np.geomspace(temps[k - 1], t_end, fit - k)])
                planned = fit
    return SearchResult(
        best_x, best, k, stopped, tuple(history), float(np.mean(shares)) if shares else 0.0
    )
