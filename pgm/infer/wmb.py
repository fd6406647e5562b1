"""Weighted mini-bucket with cost shifting and weight optimisation: a tight upper bound on log Z.

The mini-buckets are those of :mod:`pgm.infer.mini_bucket` (min-fill order, a bucket
split first fit into mini-buckets of at most ``ibound + 1`` variables and
``max_entries`` states). Each mini-bucket ``j`` of variable ``v`` holds a log table
``θ_j`` over its clique and a weight ``w_j > 0`` (the weights of a bucket sum to 1) and
sends ``m_j = w_j log Σ_v exp(B_j / w_j)`` to the mini-bucket that holds its scope next,
where ``B_j`` is ``θ_j`` plus the messages it received. By Hölder's inequality the sum of
the roots' messages bounds log Z from above **for any split of the tables among the
mini-buckets and any such weights** (Liu & Ihler 2011). Both are tuned to lower it:

- cost shifting (moment matching): the mini-buckets of a bucket are given the same
  marginal on ``v`` under their beliefs, ``θ_j += w_j (Σ_k w_k log μ_k − log μ_j)``; the
  shifts sum to zero, so the tables' total is unchanged (a reparameterisation);
- weights: a step along the bound's gradient, the beliefs' conditional entropies
  ``H_j(v | separator)``, ``w_j ∝ w_j exp(−step · w_j (H_j − Σ_k w_k H_k))``.

A mini-bucket's belief is ``q_j(x_v | x_sep) · b_parent(x_sep)``, with
``q_j = exp((B_j − m_j) / w_j)`` and the parent's belief marginal on the separator,
which a backward sweep computes. One iteration is a backward sweep and a forward sweep
(shift, step the weights, send the message). The beliefs of later buckets are a sweep
old when a bucket is shifted, so a sweep may raise the bound: then the best tables are
restored and the shifts and the weight step halved (four times in a row: stop). Every
forward sweep's total is a valid bound for the tables and weights it ended with; the
smallest is kept (with its tables and weights, which :mod:`pgm.infer.wmb_sampling` uses
as a proposal). With no bucket split the bound is exact after the first sweep.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from pgm.errors import SpecError
from pgm.infer.mini_bucket import partition_bucket
from pgm.tables import LogTables, expand, logsumexp

__all__ = [
    "MiniBucket",
    "WMBResult",
    "conditional",
    "forward_messages",
    "sized_entries",
    "total_entries",
    "wmb",
]


@dataclass(frozen=True, eq=False)
class MiniBucket:
    """One mini-bucket of the tightened bound.

    | field    | type          | meaning                                                 |
    |----------|---------------|---------------------------------------------------------|
    | var      | int           | the variable it eliminates                              |
    | axes     | sorted ints   | its clique (``var`` included)                           |
    | sep      | sorted ints   | ``axes`` less ``var``: the scope of its message         |
    | theta    | array         | its log table over ``axes`` after the cost shifts (nats) |
    | weight   | float         | its Hölder weight (its bucket's weights sum to 1)       |
    | children | ints          | the mini-buckets whose messages it receives             |
    """

    var: int
    axes: tuple[int, ...]
    sep: tuple[int, ...]
    theta: np.ndarray
    weight: float
    children: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class WMBResult:
    """The tightened bound and the mini-buckets that give it.

    | field      | type                | meaning                                           |
    |------------|---------------------|---------------------------------------------------|
    | upper      | float               | the upper bound on log Z (nats)                   |
    | initial    | float               | the first sweep's: uniform weights, no shift      |
    | exact      | bool                | no bucket was split: ``upper`` is log Z           |
    | buckets    | per order position  | the indices of that variable's mini-buckets       |
    | nodes      | MiniBucket tuple    | every mini-bucket (children before parents)       |
    | order      | ints                | the elimination order                             |
    | constant   | float               | tables without variables, + log sizes of the      |
    |            |                     | order's variables in no table                     |
    | iterations | int                 | tightening sweeps run                             |
    | history    | floats              | each forward sweep's bound                        |
    | stopped    | str                 | "exact", "converged", "max_iter" or "time_limit"  |
    | splits     | int                 | buckets split into more than one mini-bucket      |
    | largest    | int                 | entries of the largest mini-bucket                |

    ``initial`` equals :func:`pgm.infer.mini_bucket.mini_bucket`'s bound (the same
    mini-buckets).
    """

    upper: float
    initial: float
    exact: bool
    buckets: tuple[tuple[int, ...], ...]
    nodes: tuple[MiniBucket, ...]
    order: tuple[int, ...]
    constant: float
    iterations: int
    history: tuple[float, ...]
    stopped: str
    splits: int
    largest: int

    def report(self) -> dict:
        """A JSON-able summary (no tables)."""
        return {
            "upper": self.upper,
            "initial": self.initial,
            "exact": self.exact,
            "iterations": self.iterations,
            "stopped": self.stopped,
            "splits": self.splits,
            "mini_buckets": len(self.nodes),
            "largest": self.largest,
        }


class _Buckets:
    """Items ``(axes, payload)`` filed under the first of their variables in ``order``:
    the bucket that a scan of the live items at each variable would give them to, in
    the same sequence (tables in index order, then messages as they are made), without
    the scan (quadratic: 10^8 membership tests on relational_4's 10,200 variables)."""

    def __init__(self, order, items) -> None:
        self.position = {v: i for i, v in enumerate(order)}
        self.filed: dict[int, list] = {}
        self.unplaced: list = []
        for item in items:
            self.add(item)

    def add(self, item) -> None:
        first = min((a for a in item[0] if a in self.position), key=self.position.get, default=None)
        if first is None:
            self.unplaced.append(item)
        else:
            self.filed.setdefault(first, []).append(item)

    def take(self, v: int) -> list:
        return self.filed.pop(v, [])


def _build(tables: LogTables, order, ibound, max_entries):
    sizes = tables.sizes
    constant = 0.0
    live: list[tuple[tuple[int, ...], tuple[str, int]]] = []
    for i, (axes, t) in enumerate(zip(tables.axes, tables.tables)):
        if axes:
            live.append((axes, ("table", i)))
        else:
            constant += float(t)
    placed = _Buckets(order, live)
    nodes: list[MiniBucket] = []
    buckets: list[tuple[int, ...]] = []
    for v in order:
        bucket = placed.take(v)
        if not bucket:
            constant += math.log(sizes[v])
            buckets.append(())
            continue
        ids = []
        for members in partition_bucket(bucket, sizes, ibound, max_entries):
            axes = tuple(sorted(set().union(*(a for a, _ in members))))
            theta = np.zeros([sizes[a] for a in axes])
            children = []
            for a, (what, k) in members:
                if what == "table":
                    theta = theta + expand(np.asarray(tables.tables[k]), a, axes)
                else:
                    children.append(k)
            sep = tuple(a for a in axes if a != v)
            ids.append(len(nodes))
            nodes.append(MiniBucket(v, axes, sep, theta, 1.0, tuple(children)))
            if sep:
                placed.add((sep, ("node", ids[-1])))
        weight = 1.0 / len(ids)
        for j in ids:
            nodes[j] = _with(nodes[j], weight=weight)
        buckets.append(tuple(ids))
    if placed.unplaced:
        missing = sorted(set().union(*(a for a, _ in placed.unplaced)))
        raise SpecError(f"wmb: order must hold every variable of the tables; missing {missing[:5]}")
    return nodes, tuple(buckets), constant


def total_entries(tables: LogTables, order, max_entries: int, ibound: int | None = None) -> int:
    """Entries of all mini-buckets at ``max_entries`` (from the scopes: no table built)."""
    sizes = tables.sizes
    placed = _Buckets(order, [(a, None) for a in tables.axes if a])
    total = 0
    for v in order:
        bucket = placed.take(v)
        for members in partition_bucket(bucket, sizes, ibound, max_entries) if bucket else ():
            axes = set().union(*(a for a, _ in members))
            total += math.prod(sizes[a] for a in axes)
            sep = tuple(sorted(axes - {v}))
            if sep:
                placed.add((sep, None))
    return total


def sized_entries(
    tables: LogTables, order, budget: int, largest: int, smallest: int = 1 << 8
) -> int:
    """The largest power of two ``≤ largest`` (at least ``smallest``) whose mini-buckets
    hold at most ``budget`` entries in all: the per-mini-bucket size that keeps one sweep's
    cost within ``budget``, from the scopes alone (the same on every machine)."""
    size = 1 << (max(largest, 1).bit_length() - 1)
    while size > smallest and total_entries(tables, order, size) > budget:
        size //= 2
    return size


def _with(node: MiniBucket, **changes) -> MiniBucket:
    return MiniBucket(**{**node.__dict__, **changes})


def _message(b: np.ndarray, axis: int, w: float) -> np.ndarray:
    """``w log Σ exp(b / w)`` over ``axis``."""
    return logsumexp(b, axis) if w == 1.0 else w * logsumexp(b / w, axis)


def conditional(b: np.ndarray, msg: np.ndarray, axis: int, w: float) -> np.ndarray:
    """``log q = (b − m) / w`` with ``m`` (the message, ``axis`` removed) broadcast back;
    ``−inf`` where the message is (no mass: never sampled, no NaN)."""
    m = np.expand_dims(msg, axis)
    with np.errstate(invalid="ignore"):
        out = (b - m) / w
    return np.where(np.isneginf(m), -np.inf, out)


def _received(nodes, j, messages) -> np.ndarray:
    node = nodes[j]
    b = node.theta
    for c in node.children:
        b = b + expand(messages[c], nodes[c].sep, node.axes)
    return b


def forward_messages(nodes, buckets) -> list[np.ndarray]:
    """Every mini-bucket's message for its current tables and weights."""
    messages: list[np.ndarray] = [np.zeros(())] * len(nodes)
    for ids in buckets:
        for j in ids:
            node = nodes[j]
            b = _received(nodes, j, messages)
            messages[j] = _message(b, node.axes.index(node.var), node.weight)
    return messages


def _beliefs(nodes, j, b, msg, beta):
    """log belief of mini-bucket ``j`` over its clique: ``q_j`` sums to 1 over the
    variable and ``beta`` (the parent's belief marginal) to 1, so this sums to 1."""
    node = nodes[j]
    axis = node.axes.index(node.var)
    return conditional(b, msg, axis, node.weight) + expand(beta[j], node.sep, node.axes)


def _forward(nodes, buckets, beta, rate: float, step: float):
    """One forward sweep: shift, step the weights, send; returns the bound's messages."""
    messages: list[np.ndarray] = [np.zeros(())] * len(nodes)
    for ids in buckets:
        received = {j: _received(nodes, j, messages) for j in ids}
        if len(ids) > 1:
            _tighten(nodes, ids, received, beta, rate, step)
        for j in ids:
            node = nodes[j]
            messages[j] = _message(received[j], node.axes.index(node.var), node.weight)
    return messages


def _tighten(nodes, ids, received, beta, rate, step):
    """Moment matching on the bucket's variable (``rate`` of the full shift; the shifts
    sum to zero) and a step on the weights along the bound's gradient, the conditional
    entropies (taken at the beliefs before the shift: any weights give a bound)."""
    logmu, entropy = [], []
    for j in ids:
        node = nodes[j]
        axis = node.axes.index(node.var)
        msg = _message(received[j], axis, node.weight)
        logq = conditional(received[j], msg, axis, node.weight)
        logb = logq + expand(beta[j], node.sep, node.axes)
        others = tuple(a for a in range(logb.ndim) if a != axis)
        mu = logsumexp(logb, others) if others else logb
        total = logsumexp(mu, 0)
        total = total if np.isfinite(total) else 0.0
        p = np.exp(logb - total)
        entropy.append(-float(np.sum(p * np.where(p > 0, logq, 0.0))))
        logmu.append(mu - total)
    stacked = np.stack(logmu)
    ok = np.all(np.isfinite(stacked), axis=0)  # shift only where every marginal has mass
    weights = np.array([nodes[j].weight for j in ids])
    safe = np.where(ok, stacked, 0.0)
    average = weights @ safe
    h = np.array(entropy)
    stepped = weights * np.exp(np.clip(-step * weights * (h - weights @ h), -30.0, 30.0))
    stepped = np.maximum(stepped / stepped.sum(), 1e-6)
    stepped = stepped / stepped.sum()
    for k, (j, w) in enumerate(zip(ids, weights)):
        node = nodes[j]
        shift = np.where(ok, rate * w * (average - safe[k]), 0.0)
        shape = [1] * len(node.axes)
        shape[node.axes.index(node.var)] = shift.size
        shift = shift.reshape(shape)
        nodes[j] = _with(node, theta=node.theta + shift, weight=float(stepped[k]))
        received[j] = received[j] + shift


def _backward(nodes, buckets, messages) -> list[np.ndarray]:
    """Each mini-bucket's parent-belief marginal on its separator (log)."""
    beta: list[np.ndarray] = [np.zeros(())] * len(nodes)
    for ids in reversed(buckets):
        for j in ids:
            node = nodes[j]
            b = _received(nodes, j, messages)
            logb = _beliefs(nodes, j, b, messages[j], beta)
            for c in node.children:
                drop = tuple(i for i, a in enumerate(node.axes) if a not in nodes[c].sep)
                beta[c] = logsumexp(logb, drop) if drop else logb
    return beta


def wmb(
    tables: LogTables,
    order: tuple[int, ...],
    *,
    ibound: int | None = None,
    max_entries: int = 1 << 18,
    max_iter: int = 20,
    time_limit: float | None = None,
    step: float = 1.0,
    tol: float = 1e-4,
) -> WMBResult:
    """The tightened weighted mini-bucket bound on log Z of ``tables`` along ``order``
    (every unobserved variable).

    ``max_iter`` forward-and-backward iterations at most, stopping when a sweep lowers
    the bound by less than ``tol`` nats or ``time_limit`` seconds have passed (checked
    before each iteration, from the last one's duration).
    """
    if ibound is not None and (
        isinstance(ibound, bool) or not isinstance(ibound, int) or ibound < 1
    ):
        raise SpecError(f"wmb: ibound must be a positive integer or None, got {ibound!r}")
    if isinstance(max_entries, bool) or not isinstance(max_entries, int) or max_entries < 1:
        raise SpecError(f"wmb: max_entries must be a positive integer, got {max_entries!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise SpecError(f"wmb: max_iter must be a positive integer, got {max_iter!r}")
    t0 = time.perf_counter()
    nodes, buckets, constant = _build(tables, order, ibound, max_entries)
    splits = sum(len(ids) > 1 for ids in buckets)
    largest = max((n.theta.size for n in nodes), default=1)
    roots = [j for j, n in enumerate(nodes) if not n.sep]

    def total(messages):
        return constant + float(sum(float(messages[j]) for j in roots))

    messages = forward_messages(nodes, buckets)
    initial = total(messages)
    best, best_nodes, history = initial, list(nodes), [initial]
    stopped = "exact" if splits == 0 else "max_iter"
    worse, rate = 0, 1.0
    last = time.perf_counter() - t0
    while splits and len(history) <= max_iter:
        if time_limit is not None and time.perf_counter() - t0 + last > time_limit:
            stopped = "time_limit"
            break
        start = time.perf_counter()
        beta = _backward(nodes, buckets, messages)
        messages = _forward(nodes, buckets, beta, rate, step)
        bound = total(messages)
        history.append(bound)
        last = time.perf_counter() - start
        if bound < best:
            gain, best, best_nodes, worse = best - bound, bound, list(nodes), 0
            if gain < tol:
                stopped = "converged"
                break
        else:  # the weight step overshot: back to the best, half the step
            worse += 1
            if worse >= 4:
                stopped = "converged"
                break
            nodes, step, rate = list(best_nodes), step / 2, rate / 2
            messages = forward_messages(nodes, buckets)
    return WMBResult(
        upper=best,
        initial=initial,
        exact=splits == 0,
        buckets=buckets,
        nodes=tuple(best_nodes),
        order=tuple(order),
        constant=constant,
        iterations=len(history) - 1,
        history=tuple(history),
        stopped=stopped,
        splits=splits,
        largest=int(largest),
    )
