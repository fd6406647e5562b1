"""Loopy belief propagation on the factor graph: sum-product (marginals, Bethe log Z) and
max-product (MAP, decoded), damped, in log space, vectorised over factors of one shape.

Messages live on the edges (factor f, variable v): ``ν_{f→v}`` and ``μ_{v→f}``, each an
array ``(E, D)`` (``D`` the largest domain; entries past a variable's size are unused).
One iteration updates every message at once (a flooding schedule): factors with the
same table shape are stacked and their outgoing messages computed by one broadcast sum
and one reduction per scope position (``logsumexp`` for sum-product, ``max`` for
max-product); a variable's messages are its belief (the sum of its incoming messages,
gathered with ``np.add.reduceat``) minus the incoming one. New factor messages are
damped geometrically, ``ν ← damping·ν_old + (1 − damping)·ν_new``, and normalised.

Hard zeros: a message's log-probabilities are floored at ``FLOOR`` (−1e5, whose exp is
exactly 0 in float64) so that the leave-one-out subtraction never meets ``−inf − −inf``;
the tables keep their ``−inf``. The floor is exact unless a table's entries span more
than ≈ 1e5 nats. When every state of a variable is zeroed by its messages (or a table
is zero everywhere) the evidence is impossible: sum-product then reports log Z = −inf
(``bp_marginals`` raises :class:`~pgm.errors.ImpossibleEvidenceError`).

Before it starts, every table whose scope lies inside another table's scope is added
into it (:func:`merge_subsumed`): the distribution is the same, and the short loops
that such pairs make (two factors over one pair of variables) are gone.

Convergence: the residual is the largest change of a normalised log-message in the
last iteration; ``converged`` when it falls below ``tol`` within ``max_iter``
iterations. Every answer carries ``iterations``, ``residual`` and ``converged``, and a
run that did not converge warns with :class:`BPConvergenceWarning`.

Exact on trees (and forests): sum-product gives the exact marginals and, at the fixed
point, the Bethe estimate of log Z is exact; max-product's beliefs are max-marginals,
whose argmax is the MAP when it is unique. On loopy graphs both are approximations
without a bound (:mod:`pgm.infer.mini_bucket` gives bounds). Max-product decoding takes
each variable's belief argmax, then improves it by ICM sweeps (each variable set to its
best value given the others), which never lowers the score.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from pgm.context import Context
from pgm.errors import ImpossibleEvidenceError, SpecError
from pgm.graph import FactorGraph
from pgm.infer.marginals import Marginals
from pgm.tables import LogTables, evaluate, expand, logsumexp
from pgm.variables import Value

__all__ = [
    "BPConvergenceWarning",
    "BPResult",
    "FLOOR",
    "LoopyBP",
    "bp_marginals",
    "loopy_bp",
    "merge_subsumed",
]

FLOOR = -1e5
"""Smallest log-probability a message holds (exp(FLOOR) == 0.0 in float64)."""

KINDS = ("sum", "max")


class BPConvergenceWarning(UserWarning):
    """Loopy BP stopped at ``max_iter`` with a residual above ``tol``: its answer is the last
    iterate, not a fixed point."""


@dataclass(frozen=True, eq=False)
class BPResult:
    """What a run of loopy BP found.

    | field         | shape / type        | meaning                                        |
    |---------------|---------------------|------------------------------------------------|
    | kind          | "sum" or "max"      | sum-product or max-product                     |
    | log_beliefs   | (n, D)              | normalised log-beliefs per variable (entries   |
    |               |                     | past a variable's size are ``-inf``)           |
    | log_partition | float               | Bethe estimate of log Z (sum) or the decoded   |
    |               |                     | assignment's total log-potential (max), nats   |
    | assignment    | (n,) int or None    | decoded value indices (max-product only)       |
    | iterations    | int                 | message updates run                            |
    | residual      | float               | largest log-message change in the last one     |
    | converged     | bool                | ``residual < tol`` within ``max_iter``         |
    """

    kind: str
    log_beliefs: np.ndarray
    log_partition: float
    assignment: np.ndarray | None
    iterations: int
    residual: float
    converged: bool

    def report(self) -> dict[str, Any]:
        """The convergence report as plain values (for stats and the CLI)."""
        return {
            "iterations": self.iterations,
            "residual": float(self.residual),
            "converged": bool(self.converged),
        }


@dataclass(frozen=True)
class _Group:
    factors: tuple[int, ...]  # indices into tables.axes
    shape: tuple[int, ...]
    edges: np.ndarray  # (m, r) edge ids


@dataclass(frozen=True)
class _Structure:
    edge_var: np.ndarray  # (E,)
    groups: tuple[_Group, ...]
    var_order: np.ndarray  # edges sorted by variable
    var_starts: np.ndarray  # segment starts in var_order
    var_with_edges: np.ndarray  # the variable of each segment
    degree: np.ndarray  # (n,) factors per variable
    valid: np.ndarray  # (n, D) bool: state exists
    width: int  # D


def _structure(tables: LogTables) -> _Structure:
    sizes = tables.sizes
    n = len(sizes)
    edge_var: list[int] = []
    by_shape: dict[tuple[int, ...], tuple[list[int], list[list[int]]]] = {}
    for f, axes in enumerate(tables.axes):
        if not axes:
            continue
        ids = list(range(len(edge_var), len(edge_var) + len(axes)))
        edge_var.extend(axes)
        shape = tuple(sizes[a] for a in axes)
        members, edges = by_shape.setdefault(shape, ([], []))
        members.append(f)
        edges.append(ids)
    groups = tuple(
        _Group(tuple(m), shape, np.array(e, dtype=np.intp)) for shape, (m, e) in by_shape.items()
    )
    ev = np.array(edge_var, dtype=np.intp)
    order = np.argsort(ev, kind="stable")
    vars_sorted = ev[order]
    starts = np.flatnonzero(np.r_[True, vars_sorted[1:] != vars_sorted[:-1]]) if ev.size else ev
    width = max(sizes)
    valid = np.arange(width)[None, :] < np.array(sizes)[:, None]
    return _Structure(
        ev,
        groups,
        order,
        starts,
        vars_sorted[starts] if ev.size else ev,
        np.bincount(ev, minlength=n),
        valid,
        width,
    )


def merge_subsumed(tables: LogTables) -> LogTables:
    """The same distribution with every table whose scope lies inside another's added into
    that one (a factor over (a, b) and one over (a, b, c) make a loop that BP would
    count twice; unary tables merge as well, which changes nothing for BP)."""
    order = sorted(range(len(tables.axes)), key=lambda f: -len(tables.axes[f]))
    hosts: list[int] = []
    merged: dict[int, np.ndarray] = {}
    containing: dict[int, list[int]] = {}
    for f in order:
        axes = tables.axes[f]
        if not axes:
            hosts.append(f)
            merged[f] = np.asarray(tables.tables[f])
            continue
        host = next(
            (g for g in containing.get(axes[0], []) if set(axes) <= set(tables.axes[g])), None
        )
        if host is None:
            hosts.append(f)
            merged[f] = np.asarray(tables.tables[f])
            for a in axes:
                containing.setdefault(a, []).append(f)
        else:
            merged[host] = merged[host] + expand(tables.tables[f], axes, tables.axes[host])
    if len(hosts) == len(tables.axes):
        return tables
    keep = sorted(hosts)
    return LogTables(
        tables.sizes,
        tuple(tables.axes[f] for f in keep),
        tuple(merged[f] for f in keep),
        tables.observed,
    )


def _normalise(logm: np.ndarray, valid: np.ndarray, kind: str) -> np.ndarray:
    """Rows of log-messages made log-probabilities (sum) or max-0 (max), floored; rows that
    are all zero potential (contradiction) become uniform."""
    logm = np.where(valid, logm, -np.inf)
    norm = logsumexp(logm, axis=1, keepdims=True) if kind == "sum" else logm.max(1, keepdims=True)
    out = np.where(np.isfinite(norm), logm - np.where(np.isfinite(norm), norm, 0.0), 0.0)
    return np.where(valid, np.maximum(out, FLOOR), FLOOR)


def _factor_stack(tables: LogTables, group: _Group) -> np.ndarray:
    return np.stack([np.asarray(tables.tables[f]) for f in group.factors])


def _gather(mu: np.ndarray, group: _Group, j: int) -> np.ndarray:
    r = len(group.shape)
    shape = [group.edges.shape[0]] + [1] * r
    shape[1 + j] = group.shape[j]
    return mu[group.edges[:, j], : group.shape[j]].reshape(shape)


def _factor_messages(
    stacks: list[np.ndarray], s: _Structure, mu: np.ndarray, kind: str
) -> np.ndarray:
    new = np.full_like(mu, FLOOR)
    for group, table in zip(s.groups, stacks):
        r = len(group.shape)
        incoming = [_gather(mu, group, j) for j in range(r)]
        total = table
        for m in incoming:
            total = total + m
        for j in range(r):
            rest = total - incoming[j] if r > 1 else table
            drop = tuple(1 + k for k in range(r) if k != j)
            if drop:
                out = logsumexp(rest, axis=drop) if kind == "sum" else rest.max(axis=drop)
            else:
                out = rest
            new[group.edges[:, j], : group.shape[j]] = out
    return new


def _beliefs(s: _Structure, nu: np.ndarray, n: int) -> np.ndarray:
    b = np.zeros((n, s.width))
    if s.edge_var.size:
        b[s.var_with_edges] = np.add.reduceat(nu[s.var_order], s.var_starts, axis=0)
    return b


def loopy_bp(
    tables: LogTables,
    *,
    kind: str = "sum",
    damping: float = 0.5,
    max_iter: int = 500,
    tol: float = 1e-8,
    icm_sweeps: int = 10,
) -> BPResult:
    """Run sum- or max-product loopy BP on ``tables`` (conditioned on evidence or not)."""
    _check_options(kind, damping, max_iter, tol)
    tables = merge_subsumed(tables)
    s = _structure(tables)
    n = len(tables.sizes)
    stacks = [_factor_stack(tables, g) for g in s.groups]
    valid_e = s.valid[s.edge_var]
    nu = _normalise(np.zeros((s.edge_var.size, s.width)), valid_e, kind)
    mu = nu.copy()
    residual, iterations = np.inf, 0
    for iterations in range(1, max_iter + 1):
        new = _normalise(_factor_messages(stacks, s, mu, kind), valid_e, kind)
        if damping > 0 and iterations > 1:
            new = _normalise(damping * nu + (1 - damping) * new, valid_e, kind)
        residual = float(np.abs(new - nu).max()) if new.size else 0.0
        nu = new
        b = _beliefs(s, nu, n)
        mu = _normalise(b[s.edge_var] - nu, valid_e, kind)
        if residual < tol:
            break
    converged = bool(residual < tol)
    raw = _beliefs(s, nu, n)
    # every state of some variable got a hard zero from a message (or a table is zero
    # everywhere): the evidence is impossible, which the floored messages would hide
    zero = bool((np.where(s.valid, raw, -np.inf).max(axis=1) < FLOOR / 2).any())
    zero = zero or any(not np.isfinite(np.max(t)) for t in tables.tables if np.size(t))
    b = _normalise(raw, s.valid, kind)
    log_beliefs = np.where(s.valid, b, -np.inf)
    constant = sum(float(t) for a, t in zip(tables.axes, tables.tables) if not a)
    if kind == "sum":
        log_z = -np.inf if zero else constant + _bethe(tables, s, stacks, mu, log_beliefs)
        assignment = None
    else:
        assignment = _icm(tables, np.argmax(log_beliefs, axis=1), icm_sweeps)
        log_z = float(tables.score(assignment[None])[0])
    return BPResult(kind, log_beliefs, float(log_z), assignment, iterations, residual, converged)


def _bethe(
    tables: LogTables, s: _Structure, stacks: list[np.ndarray], mu: np.ndarray, log_b: np.ndarray
) -> float:
    """log Z_Bethe = Σ_f E_bf[φ_f] + H(b_f) − Σ_v (d_v − 1) H(b_v)."""
    total = 0.0
    for group, table in zip(s.groups, stacks):
        r = len(group.shape)
        joint = table
        for j in range(r):
            joint = joint + _gather(mu, group, j)
        axes = tuple(range(1, r + 1))
        norm = logsumexp(joint, axis=axes, keepdims=True)
        log_bf = joint - np.where(np.isfinite(norm), norm, 0.0)
        bf = np.exp(log_bf)
        with np.errstate(invalid="ignore"):
            terms = np.where(bf > 0, bf * (table - log_bf), 0.0)
        total += float(terms.sum())
    bv = np.exp(log_b)
    with np.errstate(invalid="ignore"):
        neg_entropy = np.where(bv > 0, bv * log_b, 0.0).sum(axis=1)
    total += float(((s.degree - 1) * neg_entropy).sum())
    return total


def _icm(tables: LogTables, x: np.ndarray, sweeps: int) -> np.ndarray:
    """Coordinate ascent from ``x``: each variable to its best value given the rest."""
    x = np.array(x, dtype=np.intp)
    of_var: list[list[int]] = [[] for _ in tables.sizes]
    for f, axes in enumerate(tables.axes):
        for a in axes:
            of_var[a].append(f)
    for _ in range(sweeps):
        changed = False
        for v, fs in enumerate(of_var):
            if tables.sizes[v] == 1 or not fs:
                continue
            local = np.zeros(tables.sizes[v])
            for f in fs:
                axes = tables.axes[f]
                idx = tuple(slice(None) if a == v else x[a] for a in axes)
                local = local + tables.tables[f][idx]
            best = int(np.argmax(local))
            if local[best] > local[x[v]]:
                x[v] = best
                changed = True
        if not changed:
            break
    return x


def _check_options(kind: str, damping: object, max_iter: object, tol: object) -> None:
    if kind not in KINDS:
        raise SpecError(f"loopy BP: kind must be one of {list(KINDS)}, got {kind!r}")
    if isinstance(damping, bool) or not isinstance(damping, (int, float)) or not 0 <= damping < 1:
        raise SpecError(f"loopy BP: damping must be a number in [0, 1), got {damping!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise SpecError(f"loopy BP: max_iter must be a positive integer, got {max_iter!r}")
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0:
        raise SpecError(f"loopy BP: tol must be a positive number, got {tol!r}")


def _warn(result: BPResult, what: str) -> None:
    if not result.converged:
        warnings.warn(
            f"{what}: loopy BP did not converge in {result.iterations} iterations "
            f"(residual {result.residual:.3g}); the answer is the last iterate "
            f"(raise max_iter or damping)",
            BPConvergenceWarning,
            stacklevel=3,
        )


@dataclass(frozen=True)
class LoopyBP:
    """Approximate MAP by max-product loopy BP (decoded by belief argmax, then ICM).

    | option     | default | meaning                                              |
    |------------|---------|------------------------------------------------------|
    | damping    | 0.5     | weight of the old message, in [0, 1)                 |
    | max_iter   | 500     | message updates at most                              |
    | tol        | 1e-8    | converged when no log-message changes more than this |
    | icm_sweeps | 10      | coordinate-ascent sweeps after decoding (0: none)    |

    ``stats`` holds ``iterations``, ``residual`` and ``converged``; not converging also
    warns (:class:`BPConvergenceWarning`). Exact on trees when the MAP is unique. With
    ``top_k > 1`` ranks 2..k come from the assignments one variable away from the
    decoded MAP (a heuristic: no k-best guarantee).
    """

    name: ClassVar[str] = "bp"
    damping: float = 0.5
    max_iter: int = 500
    tol: float = 1e-8
    icm_sweeps: int = 10

    def __post_init__(self) -> None:
        _check_options("max", self.damping, self.max_iter, self.tol)

    def search(
        self, graph: FactorGraph, tables: LogTables, top_k: int
    ) -> tuple[np.ndarray, dict[str, Any]]:
        result = loopy_bp(
            tables,
            kind="max",
            damping=self.damping,
            max_iter=self.max_iter,
            tol=self.tol,
            icm_sweeps=self.icm_sweeps,
        )
        _warn(result, "backend 'bp'")
        found = result.assignment[None]
        if top_k > 1:
            found = np.concatenate([found, _one_changes(result.assignment, tables.sizes)])
        return found, {"method": "max-product", **result.report()}


def _one_changes(x: np.ndarray, sizes: tuple[int, ...]) -> np.ndarray:
    """Every assignment that differs from ``x`` in one variable (the candidates for ranks
    2..k: a heuristic, the true k-best may differ in several)."""
    rows = [np.zeros((0, len(sizes)), dtype=np.intp)]
    for v, s in enumerate(sizes):
        if s > 1:
            alt = np.repeat(x[None], s - 1, axis=0)
            alt[:, v] = [i for i in range(s) if i != x[v]]
            rows.append(alt)
    return np.concatenate(rows)


def bp_marginals(
    graph: FactorGraph,
    context: Context | Mapping[str, float] | None = None,
    evidence: Mapping[str, Value] | None = None,
    *,
    damping: float = 0.5,
    max_iter: int = 500,
    tol: float = 1e-8,
) -> Marginals:
    """Approximate marginals and the Bethe log Z by sum-product loopy BP.

    ``method`` is ``"bp"``; ``stats`` holds the convergence report (``iterations``,
    ``residual``, ``converged``), and not converging warns. Exact on trees.
    """
    observed = graph.evidence_indices(evidence)
    t0 = time.perf_counter()
    tables = evaluate(graph, context).observe(observed)
    result = loopy_bp(tables, kind="sum", damping=damping, max_iter=max_iter, tol=tol)
    _warn(result, "bp_marginals")
    if not np.isfinite(result.log_partition):
        raise ImpossibleEvidenceError("bp_marginals: the evidence has probability zero")
    probs = {}
    for v, var in enumerate(graph.variables):
        if v in observed:
            continue
        p = np.exp(result.log_beliefs[v, : var.size])
        probs[var.name] = p / p.sum()
    stats = {**result.report(), "search_ms": (time.perf_counter() - t0) * 1e3}
    return Marginals(probs, result.log_partition, dict(evidence or {}), "bp", stats)
