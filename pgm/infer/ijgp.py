"""Iterative join-graph propagation (IJGP): sum-product over clusters of variables, for
marginals and an estimate of log Z where exact elimination does not fit.

**The join graph.** Variables are eliminated along a min-fill order as in exact
elimination, but only as a schematic (scopes, no tables): each bucket (the tables and
schematic messages that hold the variable ``v`` being eliminated) is split first-fit,
largest scope first, into *mini-buckets* whose joint scope has at most ``max_entries``
states (and at most ``ibound + 1`` variables when ``ibound`` is given). Each mini-bucket
is a *cluster*: it holds the product of the original tables placed in it. A cluster
over scope ``A`` sends its schematic message ``A \\ {v}`` to the bucket of the first of
those variables in the order; the edge to the mini-bucket that receives it carries the
separator ``A \\ {v}``, and the mini-buckets of one bucket are chained by edges over
``{v}``. For every variable the clusters and edges that hold it form a tree, so the
region free energy below counts each variable once; when no bucket is split the graph
is a join tree and one forward and backward sweep is exact.

**Messages** (log space, floored at :data:`~pgm.infer.loopy_bp.FLOOR` like loopy BP's):
``m_{A→B}(S) = log Σ_{A \\ S} exp(ψ_A + Σ_{C ≠ B} m_{C→A})``, normalised. One iteration
is a forward sweep over the clusters in elimination order (each sends to its neighbours
later in the order, from the newest incoming messages) and a backward sweep (to those
earlier), so every message is updated once per iteration; ``damping`` mixes the new
message with the old one geometrically. The residual is the largest change of a
normalised log-message in the last iteration; ``converged`` when it is below ``tol``.
A run stops at ``max_iter`` iterations, or at ``time_limit`` seconds (checked between
sweeps): both are reported, and not converging warns (:class:`IJGPConvergenceWarning`).

**Answers.** The marginal of a variable is taken from the smallest cluster holding it
(its belief ``ψ_A + Σ incoming``, normalised and summed down). The estimate of log Z is
the join graph's region free energy at the final messages,
``Σ_A (E_{b_A}[ψ_A] + H(b_A)) − Σ_edges H(b_S)`` (``b_S ∝ m_{A→B} · m_{B→A}``), which is
exact on a join tree and Bethe's on the factor graph when every cluster is one table.

**Cost.** Memory: the clusters' tables and the messages (``entries`` in the result);
time per iteration: about three passes over every cluster's table. ``auto_entries``
picks the largest cluster size (a power of two) whose clusters' total entries fit a
budget, from the schematic alone, so the choice is the same on every machine.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from pgm.errors import SpecError
from pgm.infer.loopy_bp import FLOOR
from pgm.orders import min_fill_order
from pgm.tables import LogTables, expand, logsumexp

__all__ = [
    "IJGPConvergenceWarning",
    "IJGPResult",
    "JoinGraph",
    "auto_entries",
    "ijgp",
    "join_graph",
]


class IJGPConvergenceWarning(UserWarning):
    """IJGP stopped (iteration cap or time limit) with a residual above ``tol``: its
    answer is the last iterate, not a fixed point."""


@dataclass(frozen=True)
class JoinGraph:
    """The schematic of a join graph (scopes only).

    | field    | meaning                                                             |
    |----------|---------------------------------------------------------------------|
    | scopes   | per cluster: its variables (sorted indices)                         |
    | tables   | per cluster: indices of the original tables placed in it            |
    | edges    | ``(a, b, separator)`` with ``a < b`` (cluster ids in creation order) |
    | entries  | Σ over clusters of their states (the memory of the cluster tables)  |
    | largest  | states of the largest cluster                                       |
    | splits   | buckets split into more than one mini-bucket (0: a join tree)       |
    | order    | the elimination order it was built along                            |
    """

    scopes: tuple[tuple[int, ...], ...]
    tables: tuple[tuple[int, ...], ...]
    edges: tuple[tuple[int, int, tuple[int, ...]], ...]
    entries: int
    largest: int
    splits: int
    order: tuple[int, ...] = ()


@dataclass(frozen=True, eq=False)
class IJGPResult:
    """What a run of IJGP found.

    | field         | shape / type  | meaning                                            |
    |---------------|---------------|----------------------------------------------------|
    | log_beliefs   | (n, D)        | normalised log-marginals per variable (entries     |
    |               |               | past a variable's size are ``-inf``)               |
    | log_partition | float         | the free-energy estimate of log Z (nats)           |
    | iterations    | int           | forward + backward sweeps run                      |
    | residual      | float         | largest log-message change in the last one         |
    | converged     | bool          | ``residual < tol``                                 |
    | stopped       | str           | ``"converged"``, ``"max_iter"`` or ``"time_limit"``|
    | exact         | bool          | the join graph is a join tree and it converged     |
    | graph         | JoinGraph     | the clusters it ran on                             |
    """

    log_beliefs: np.ndarray
    log_partition: float
    iterations: int
    residual: float
    converged: bool
    stopped: str
    exact: bool
    graph: JoinGraph

    def report(self) -> dict[str, Any]:
        """The convergence report as plain values (for stats and the CLI)."""
        return {
            "iterations": self.iterations,
            "residual": float(self.residual),
            "converged": bool(self.converged),
            "stopped": self.stopped,
            "clusters": len(self.graph.scopes),
            "cluster_entries": self.graph.entries,
            "largest_cluster": self.graph.largest,
            "splits": self.graph.splits,
        }


def _states(sizes, scope) -> int:
    return math.prod(sizes[a] for a in scope)


def join_graph(
    tables: LogTables,
    order: tuple[int, ...] | None = None,
    *,
    max_entries: int = 1 << 16,
    ibound: int | None = None,
) -> JoinGraph:
    """The mini-bucket join graph of ``tables`` along ``order`` (default: min-fill over
    the unobserved variables); module doc."""
    _check_positive("max_entries", max_entries)
    if ibound is not None:
        _check_positive("ibound", ibound)
    sizes = tables.sizes
    if order is None:
        free = [v for v in range(len(sizes)) if v not in tables.observed_set]
        order = tuple(min_fill_order(len(sizes), tables.axes, free))
    position = {v: i for i, v in enumerate(order)}
    # bucket items: ("t", table index, scope) or ("m", sending cluster, scope)
    buckets: dict[int, list[tuple[str, int, tuple[int, ...]]]] = {}

    def place(kind: str, ident: int, scope: tuple[int, ...]) -> None:
        first = min((a for a in scope if a in position), key=position.__getitem__, default=None)
        if first is not None:
            buckets.setdefault(first, []).append((kind, ident, scope))

    for f, axes in enumerate(tables.axes):
        if axes:
            place("t", f, tuple(axes))
    scopes: list[tuple[int, ...]] = []
    placed: list[list[int]] = []
    edges: list[tuple[int, int, tuple[int, ...]]] = []
    splits = 0
    for v in order:
        items = sorted(buckets.pop(v, []), key=lambda it: (-len(it[2]), it[2], it[0], it[1]))
        if not items:
            continue
        # each group: [scope, members, states]; a union's states are the group's times
        # the new variables' sizes (cheaper than the product over the whole union)
        groups: list[list] = []
        for item in items:
            wanted = set(item[2])
            for group in groups:
                new = wanted - group[0]
                states = group[2] * _states(sizes, new)
                if (ibound is None or len(group[0]) + len(new) <= ibound + 1) and (
                    states <= max_entries
                ):
                    group[0] |= new
                    group[1].append(item)
                    group[2] = states
                    break
            else:
                groups.append([wanted, [item], _states(sizes, wanted)])
        splits += len(groups) > 1
        previous = None
        for scope, members, _ in groups:
            c = len(scopes)
            scopes.append(tuple(sorted(scope)))
            placed.append([ident for kind, ident, _ in members if kind == "t"])
            for kind, ident, sep in members:
                if kind == "m":
                    edges.append((ident, c, sep))
            if previous is not None:
                edges.append((previous, c, (v,)))
            previous = c
            sep = tuple(a for a in scopes[c] if a != v)
            if sep:
                place("m", c, sep)
    entries = [_states(sizes, s) for s in scopes]
    return JoinGraph(
        tuple(scopes),
        tuple(tuple(p) for p in placed),
        tuple(edges),
        int(sum(entries)),
        int(max(entries, default=1)),
        splits,
        tuple(order),
    )


def auto_entries(
    tables: LogTables,
    order: tuple[int, ...] | None = None,
    *,
    budget: int = 1 << 24,
    smallest: int = 1 << 8,
    largest: int = 1 << 22,
) -> int:
    """A cluster size ``2^k`` in ``[smallest, largest]`` (powers of two) whose join
    graph's clusters hold at most ``budget`` entries in all: the largest such, found by
    bisection on ``k`` (the total grows with the cluster size; each probe builds one
    schematic, so a few probes instead of one per power of two); ``smallest`` when none
    fits. From the scopes alone: the same choice on every machine."""
    for name, value in (("budget", budget), ("smallest", smallest), ("largest", largest)):
        _check_positive(name, value)
    if smallest > largest:
        raise SpecError(f"auto_entries: smallest ({smallest}) must not exceed largest ({largest})")
    if order is None:
        free = [v for v in range(len(tables.sizes)) if v not in tables.observed_set]
        order = tuple(min_fill_order(len(tables.sizes), tables.axes, free))
    lo, hi = smallest.bit_length() - 1, largest.bit_length() - 1  # exponents
    if join_graph(tables, order, max_entries=1 << hi).entries <= budget:
        return 1 << hi
    while hi - lo > 1:  # invariant: 2^hi does not fit; 2^lo fits or is the smallest
        mid = (lo + hi) // 2
        if join_graph(tables, order, max_entries=1 << mid).entries <= budget:
            lo = mid
        else:
            hi = mid
    return 1 << lo


def _check_positive(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SpecError(f"ijgp: {name} must be a positive integer, got {value!r}")


def _check_options(damping, max_iter, tol, time_limit) -> None:
    if isinstance(damping, bool) or not isinstance(damping, (int, float)) or not 0 <= damping < 1:
        raise SpecError(f"ijgp: damping must be a number in [0, 1), got {damping!r}")
    _check_positive("max_iter", max_iter)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0:
        raise SpecError(f"ijgp: tol must be a positive number, got {tol!r}")
    if time_limit is not None and (
        isinstance(time_limit, bool)
        or not isinstance(time_limit, (int, float))
        or not time_limit > 0
    ):
        raise SpecError(
            f"ijgp: time_limit must be a positive number of seconds or None, got {time_limit!r}"
        )


def _shift(m: np.ndarray) -> np.ndarray:
    """A log-message shifted to maximum 0 and floored (a message's scale is arbitrary:
    the free energy normalises); all ``-inf`` (a contradiction) becomes uniform."""
    top = m.max() if m.size else 0.0
    if not np.isfinite(top):
        return np.zeros(m.shape)
    return np.maximum(m - top, FLOOR)


def _message(rest: np.ndarray, drop: tuple[int, ...]) -> np.ndarray:
    """``log Σ exp(rest)`` over the axes ``drop`` (kept as size 1), shifted and floored.
    Rows that are ``-inf`` throughout stay ``-inf`` before the floor (no NaN: the
    shift by their maximum is replaced by 0); the caller silences log(0)'s warning."""
    if not drop:
        return _shift(rest)
    top = rest.max(axis=drop, keepdims=True)
    top = np.where(top > -np.inf, top, 0.0)
    out = np.log(np.exp(rest - top).sum(axis=drop, keepdims=True)) + top
    return _shift(out)


def ijgp(
    tables: LogTables,
    *,
    max_entries: int | None = None,
    ibound: int | None = None,
    entries_budget: int = 1 << 24,
    damping: float = 0.0,
    max_iter: int = 100,
    tol: float = 1e-6,
    time_limit: float | None = None,
    order: tuple[int, ...] | None = None,
) -> IJGPResult:
    """Run IJGP on ``tables`` (conditioned on evidence or not); module doc.

    ``max_entries``: states per cluster (None: :func:`auto_entries` within
    ``entries_budget``); ``ibound``: variables per cluster at most ``ibound + 1``.
    """
    _check_options(damping, max_iter, tol, time_limit)
    _check_positive("entries_budget", entries_budget)
    t0 = time.perf_counter()
    sizes = tables.sizes
    if order is None:
        free = [v for v in range(len(sizes)) if v not in tables.observed_set]
        order = tuple(min_fill_order(len(sizes), tables.axes, free))
    if max_entries is None:
        max_entries = auto_entries(tables, order, budget=entries_budget)
    jg = join_graph(tables, order, max_entries=max_entries, ibound=ibound)
    psi = []
    for scope, fs in zip(jg.scopes, jg.tables):
        t = np.zeros([sizes[a] for a in scope])
        for f in fs:
            t = t + expand(np.asarray(tables.tables[f]), tables.axes[f], scope)
        psi.append(t)
    # per cluster its edges as (neighbour, edge, message key in, key out, shape of the
    # separator seen from the cluster, the cluster axes summed out for that separator)
    links: list[list[tuple]] = [[] for _ in jg.scopes]
    msg: dict[tuple[int, int], np.ndarray] = {}  # (e, 0): a → b; (e, 1): b → a
    for e, (a, b, sep) in enumerate(jg.edges):
        uniform = np.zeros([sizes[s] for s in sep])
        msg[(e, 0)], msg[(e, 1)] = uniform, uniform.copy()
        for c, d, key_in, key_out in ((a, b, (e, 1), (e, 0)), (b, a, (e, 0), (e, 1))):
            scope = jg.scopes[c]
            shape = tuple(sizes[x] if x in sep else 1 for x in scope)
            drop = tuple(i for i, x in enumerate(scope) if x not in sep)
            links[c].append((d, key_in, key_out, shape, drop))

    def incoming(c: int) -> np.ndarray:
        total = psi[c]
        for _d, key_in, _key_out, shape, _drop in links[c]:
            total = total + msg[key_in].reshape(shape)
        return total

    def send(c: int, later: bool) -> float:
        change = 0.0
        targets = [link for link in links[c] if (link[0] > c) == later]
        if not targets:
            return change
        belief = incoming(c)
        for _d, key_in, key_out, shape, drop in targets:
            rest = belief - msg[key_in].reshape(shape)
            new = _message(rest, drop).reshape(msg[key_out].shape)
            old = msg[key_out]
            if damping > 0:
                new = _shift(damping * old + (1 - damping) * new)
            change = max(change, float(np.abs(new - old).max()) if new.size else 0.0)
            msg[key_out] = new
        return change

    def out_of_time() -> bool:
        return time_limit is not None and time.perf_counter() - t0 > time_limit

    residual, iterations, stopped = math.inf, 0, "max_iter"
    clusters = range(len(jg.scopes))
    with np.errstate(divide="ignore"):  # log(0) of hard zeros: -inf, then floored
        for sweep in range(1, max_iter + 1):
            iterations, residual = sweep, 0.0
            for c in clusters:
                residual = max(residual, send(c, later=True))
            if out_of_time():  # checked after each sweep: an iteration can take seconds
                stopped = "time_limit"
                break
            for c in reversed(clusters):
                residual = max(residual, send(c, later=False))
            if residual < tol:
                stopped = "converged"
                break
            if out_of_time():
                stopped = "time_limit"
                break
    converged = bool(residual < tol)
    beliefs = [incoming(c) for c in clusters]
    log_z = _free_energy(tables, jg, psi, beliefs, msg)
    log_b = _marginals(sizes, jg, beliefs, tables.observed_set)
    if not np.isfinite(log_z):
        log_b = np.where(np.isfinite(log_b), log_b, -np.inf)
    exact = jg.splits == 0 and converged
    result = IJGPResult(log_b, float(log_z), iterations, residual, converged, stopped, exact, jg)
    if not converged:
        warnings.warn(
            f"ijgp: not converged after {iterations} iterations (stopped by {stopped}, "
            f"residual {residual:.3g}); the answer is the last iterate",
            IJGPConvergenceWarning,
            stacklevel=2,
        )
    return result


def _entropy_terms(log_b: np.ndarray) -> float:
    b = np.exp(log_b)
    with np.errstate(invalid="ignore"):
        return float(np.where(b > 0, b * log_b, 0.0).sum())


def _free_energy(tables: LogTables, jg: JoinGraph, psi, beliefs, msg) -> float:
    """Σ_A (E_bA[ψ_A] + H(b_A)) − Σ_e H(b_e) (nats), plus the constant tables and
    log(size) of every free variable in no cluster; −inf if a cluster has no mass."""
    total = sum(float(t) for a, t in zip(tables.axes, tables.tables) if not a)
    held = {a for s in jg.scopes for a in s}
    total += sum(
        math.log(s)
        for v, s in enumerate(tables.sizes)
        if v not in held and v not in tables.observed_set
    )
    for t, belief in zip(psi, beliefs):
        norm = logsumexp(belief, axis=tuple(range(belief.ndim)))
        if not np.isfinite(norm):
            return -math.inf
        log_b = belief - norm
        b = np.exp(log_b)
        with np.errstate(invalid="ignore"):
            total += float(np.where(b > 0, b * (t - log_b), 0.0).sum())
    for e in range(len(jg.edges)):
        joint = msg[(e, 0)] + msg[(e, 1)]
        log_b = joint - logsumexp(joint, axis=tuple(range(joint.ndim)))
        total += _entropy_terms(log_b)
    return total


def _marginals(sizes, jg: JoinGraph, beliefs, observed) -> np.ndarray:
    """Per variable the normalised log-marginal from its smallest cluster (uniform for a
    variable in no cluster, 0 for an observed one)."""
    width = max(sizes, default=1)
    out = np.full((len(sizes), width), -np.inf)
    best: dict[int, int] = {}
    for c, scope in enumerate(jg.scopes):
        for a in scope:
            if a not in best or beliefs[c].size < beliefs[best[a]].size:
                best[a] = c
    for v, s in enumerate(sizes):
        if v in best:
            c = best[v]
            scope = jg.scopes[c]
            drop = tuple(i for i, a in enumerate(scope) if a != v)
            m = logsumexp(beliefs[c], axis=drop) if drop else beliefs[c]
            norm = logsumexp(m, axis=0)
            out[v, :s] = m - norm if np.isfinite(norm) else -math.log(s)
        else:
            out[v, :s] = -math.log(s)
    return out
