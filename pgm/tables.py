"""A graph evaluated at one context: one log-potential table per factor.

All backends search over these tables (numpy), so the factor networks run once per
context. Each table spans its scope's variables in increasing declaration index
(``axes``), whatever the order of the factor's scope; :func:`expand` lays a table out
over a larger sorted set of axes for broadcasting.

Particle contexts are mixed **per factor**:
``φ̄_f(x) = log Σ_p w_p exp(φ_f(x, c_p))``. Each factor sees the context through its own
marginal over the particles, the graph's structure is kept, and every backend answers
for the same mixed graph.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from pgm.context import Context, as_context
from pgm.errors import SpecError
from pgm.factors.tabular import TabularFactor
from pgm.graph import FactorGraph

__all__ = [
    "LogTables",
    "check_context",
    "evaluate",
    "expand",
    "logsumexp",
    "mix_particles",
]


@dataclass(frozen=True, eq=False)
class LogTables:
    """Log-potential tables of every factor at one context.

    | field  | shape                          | meaning                                 |
    |--------|--------------------------------|-----------------------------------------|
    | sizes  | (n,)                           | domain size of each variable            |
    | axes   | per factor: sorted var indices | the variables a table spans, in order   |
    | tables | per factor: sizes of its axes  | log-potentials (nats); -inf = hard zero |
    | observed | sorted (var, value) pairs    | evidence applied by :meth:`observe`     |

    After :meth:`observe`, an observed variable has size 1 in ``sizes`` and no table
    spans it (each table touching it is sliced at the observed value), so every backend
    searches the unobserved variables only; value index 0 of an observed variable
    stands for its observed value (:meth:`full_indices` maps back).
    """

    sizes: tuple[int, ...]
    axes: tuple[tuple[int, ...], ...]
    tables: tuple[np.ndarray, ...]
    observed: tuple[tuple[int, int], ...] = ()

    @property
    def observed_set(self) -> frozenset[int]:
        """Indices of the observed variables."""
        return frozenset(v for v, _ in self.observed)

    @property
    def joint_size(self) -> int:
        """Number of joint assignments of the unobserved variables (Python int)."""
        out = 1
        for s in self.sizes:
            out *= s
        return out

    def observe(self, evidence: Mapping[int, int]) -> LogTables:
        """The tables conditioned on ``evidence`` (variable index → value index).

        Slices every table touching an observed variable at its value (a view, no
        copy of the rest); evidence on top of evidence adds to it.
        """
        if not evidence:
            return self
        ev = {int(v): int(i) for v, i in evidence.items()}
        already = self.observed_set & set(ev)
        if already:
            raise SpecError(f"evidence: variable index {sorted(already)[0]} is already observed")
        axes_out: list[tuple[int, ...]] = []
        tables_out: list[np.ndarray] = []
        for axes, table in zip(self.axes, self.tables):
            if not any(a in ev for a in axes):
                axes_out.append(axes)
                tables_out.append(table)
                continue
            index = tuple(ev[a] if a in ev else slice(None) for a in axes)
            axes_out.append(tuple(a for a in axes if a not in ev))
            tables_out.append(np.asarray(table[index]))
        sizes = tuple(1 if i in ev else s for i, s in enumerate(self.sizes))
        observed = tuple(sorted((*self.observed, *ev.items())))
        return LogTables(sizes, tuple(axes_out), tuple(tables_out), observed)

    def full_indices(self, indices: np.ndarray) -> np.ndarray:
        """Value indices ``(N, n)`` with the observed variables set to their values."""
        idx = np.array(indices, dtype=np.intp, copy=True).reshape(-1, len(self.sizes))
        for v, i in self.observed:
            idx[:, v] = i
        return idx

    def score(self, indices: np.ndarray) -> np.ndarray:
        """Total log-potential of ``N`` assignments (value indices ``(N, n)``) → ``(N,)``.

        Factors are summed in declaration order, so every backend reports bitwise-equal
        totals for the same assignment.
        """
        idx = np.asarray(indices, dtype=np.intp)
        total = np.zeros(idx.shape[0])
        for axes, table in zip(self.axes, self.tables):
            total = total + table[tuple(idx[:, a] for a in axes)]
        return total


def expand(values: np.ndarray, axes: tuple[int, ...], target: tuple[int, ...]) -> np.ndarray:
    """View ``values`` (leading dims = ``axes``, sorted) over the sorted ``target`` ⊇ ``axes``.

    Axes of ``target`` missing from ``axes`` get size 1; trailing dims are kept.
    """
    if axes == target:
        return values
    lead = dict(zip(axes, values.shape))
    return values.reshape([lead.get(t, 1) for t in target] + list(values.shape[len(axes) :]))


def logsumexp(
    values: np.ndarray, axis: int | tuple[int, ...], keepdims: bool = False
) -> np.ndarray:
    """``log Σ exp(values)`` over ``axis``, safe where every entry is ``-inf`` (gives ``-inf``)."""
    m = np.max(values, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(values - m), axis=axis, keepdims=True)) + m
    return out if keepdims else np.squeeze(out, axis=axis)


def mix_particles(tables: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``log Σ_p w_p exp(t_p)`` over the first axis of ``tables`` ``(P, ...)``."""
    if tables.shape[0] == 1:
        return np.asarray(tables[0], dtype=np.float64)
    with np.errstate(divide="ignore"):  # a zero weight is log 0 = -inf, exactly
        logw = np.log(weights).reshape(-1, *([1] * (tables.ndim - 1)))
    return logsumexp(tables + logw, axis=0)


def evaluate(graph: FactorGraph, context: Context | Mapping[str, float] | None) -> LogTables:
    """Evaluate every factor of ``graph`` at ``context`` (networks run once, batched).

    Tables of factors that take no context (:class:`~pgm.factors.TabularFactor`, whose
    tables are read-only) are laid out once per graph and reused, so a graph of tables
    at a single context costs no copying per call.
    """
    constant = graph.memo(("constant tables",), lambda: _constant_tables(graph))
    if context is None and constant.whole is not None:
        return constant.whole  # no factor takes a context, and none is given
    ctx = check_context(graph, context)
    single = ctx.weights.shape[0] == 1
    if single and constant.whole is not None:
        return constant.whole
    axes_all: list[tuple[int, ...]] = []
    tables: list[np.ndarray] = []
    matrices: dict[tuple[str, ...], np.ndarray] = {}  # factors often share their inputs
    for f, fixed in zip(graph.factors, constant.tables):
        if single and fixed is not None:
            axes_all.append(fixed[0])
            tables.append(fixed[1])
            continue
        if f.context not in matrices:
            matrices[f.context] = ctx.matrix(f.context)
        axes, table = _sorted_axes(
            graph, f, mix_particles(f.table(matrices[f.context]), ctx.weights)
        )
        axes_all.append(axes)
        tables.append(table)
    return LogTables(sizes=graph.sizes, axes=tuple(axes_all), tables=tuple(tables))


def _sorted_axes(graph: FactorGraph, f, table: np.ndarray) -> tuple[tuple[int, ...], np.ndarray]:
    """The table's axes in increasing variable index, and the table laid out that way."""
    scope_axes = graph.scope_axes(f)
    order = tuple(sorted(range(len(scope_axes)), key=scope_axes.__getitem__))
    if order != tuple(range(len(order))):
        table = np.ascontiguousarray(np.transpose(table, order))
    return tuple(scope_axes[i] for i in order), table


@dataclass(frozen=True, eq=False)
class _ConstantTables:
    """Per factor (axes, read-only table) when it takes no context, else None; ``whole``
    the graph's LogTables when every factor does (one particle)."""

    tables: tuple[tuple[tuple[int, ...], np.ndarray] | None, ...]
    whole: LogTables | None


def _constant_tables(graph: FactorGraph) -> _ConstantTables:
    out: list[tuple[tuple[int, ...], np.ndarray] | None] = []
    for f in graph.factors:
        if type(f) is TabularFactor:  # its table is read-only; a subclass may differ
            axes, table = _sorted_axes(graph, f, f.log_potential)
            table = table.view()
            table.setflags(write=False)
            out.append((axes, table))
        else:
            out.append(None)
    whole = None
    if all(t is not None for t in out):
        whole = LogTables(
            sizes=graph.sizes,
            axes=tuple(t[0] for t in out),
            tables=tuple(t[1] for t in out),
        )
    return _ConstantTables(tuple(out), whole)


def check_context(graph: FactorGraph, context: Context | Mapping[str, float] | None) -> Context:
    """The context as a :class:`Context`, checked against the graph's declared inputs."""
    ctx = as_context(context)
    unknown = sorted(set(ctx.values) - set(graph.contexts))
    if unknown:
        raise SpecError(
            f"context {unknown[0]!r} is not declared by the graph "
            f"(declared contexts: {list(graph.contexts)})"
        )
    missing = [c for c in graph.contexts if c not in ctx.values]
    needed = {c for f in graph.factors for c in f.context}
    missing = [c for c in missing if c in needed]
    if missing:
        raise SpecError(f"context: no value given for {missing}")
    return ctx
