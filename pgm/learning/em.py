"""Expectation maximisation of the tables from data with missing values or hidden variables.

E-step: the distinct rows of the data (with their multiplicities) are the evidence sets
of one batched elimination (:func:`pgm.infer.batched.batched_tables`), which gives each
row's exact posterior over every factor's scope; summed with the multiplicities, these
are the expected counts. M-step: a Bayesian network's conditional tables are the
normalised expected counts plus ``pseudo_count`` (as :func:`pgm.learning.fit_mle` does
with counts); any other graph of tables takes ``ipf_sweeps`` sweeps of iterative
proportional fitting towards the expected marginals (a generalised EM step, which
still never lowers the likelihood). Stops when the mean log-likelihood per row rises by
less than ``tol``, or after ``max_iter`` iterations; every iteration's figure is kept.

A hidden variable is a column missing in every row (or left out of a mapping); its
domain is the graph's. Starting points: ``init="random"`` (seeded: Dirichlet(1) columns
for a Bayesian network, N(0, 0.1²) log-potentials otherwise; the default, since a
uniform start is a fixed point for hidden variables), ``"uniform"``, ``"graph"`` (the
graph's own tables) or a FactorGraph of the same structure.
"""

from __future__ import annotations

import numpy as np

from pgm.errors import SpecError
from pgm.graph import FactorGraph
from pgm.infer.batched import batched_tables
from pgm.learning.data import MISSING, as_matrix, check_tables_only
from pgm.learning.mle import Fit, _check_prior, cpt_from_counts, ipf, rebuild, resolve_kind
from pgm.tables import LogTables, evaluate

__all__ = ["INITS", "fit_em"]

INITS = ("random", "uniform", "graph")


def _start(graph: FactorGraph, tables: LogTables, kind: str, init: object, seed: int):
    if isinstance(init, FactorGraph):
        other = evaluate(init, None)
        if init.sizes != graph.sizes or other.axes != tables.axes:
            raise SpecError("fit_em: init must be a graph of the same structure as graph")
        return [np.array(t, dtype=np.float64) for t in other.tables]
    if init not in INITS:
        raise SpecError(f"fit_em: init must be one of {list(INITS)} or a FactorGraph, got {init!r}")
    if init == "graph":
        return [np.array(t, dtype=np.float64) for t in tables.tables]
    rng = np.random.default_rng(seed)
    out = []
    for f, axes in zip(graph.factors, tables.axes):
        shape = tuple(tables.sizes[a] for a in axes)
        if kind == "bayesian":
            child = axes.index(graph.variable_index(f.scope[0]))
            raw = rng.gamma(1.0, size=shape) if init == "random" else np.ones(shape)
            out.append(cpt_from_counts(raw, child, 0.0))
        else:
            out.append(rng.normal(0, 0.1, size=shape) if init == "random" else np.zeros(shape))
    return out


def fit_em(
    graph: FactorGraph,
    data: object,
    *,
    pseudo_count: float = 0.0,
    kind: str = "auto",
    max_iter: int = 100,
    tol: float = 1e-6,
    init: object = "random",
    seed: int = 0,
    ipf_sweeps: int = 5,
) -> Fit:
    """EM for the tables of ``graph`` from ``data`` with missing entries (see
    :mod:`pgm.learning.data`); ``Fit.history`` holds the mean log-likelihood per iteration
    (of the parameters before that iteration's M-step)."""
    check_tables_only(graph, "fit_em")
    alpha = _check_prior(pseudo_count)
    kind = resolve_kind(graph, kind, "fit_em")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise SpecError(f"fit_em: max_iter must be a positive integer, got {max_iter!r}")
    matrix = as_matrix(graph, data)
    if matrix.shape[0] == 0:
        raise SpecError("fit_em: the data has no rows")
    rows, weights = np.unique(matrix, axis=0, return_counts=True)
    n = float(matrix.shape[0])
    tables = evaluate(graph, None)
    current = _start(graph, tables, kind, init, seed)
    order = graph.elimination_order()
    none = np.full((1, rows.shape[1]), MISSING, dtype=np.intp)
    evidence = np.concatenate([none, rows])  # row 0: no evidence, for log Z
    history: list[float] = []
    converged = False
    iterations = 0
    for it in range(1, max_iter + 1):
        iterations = it
        now = LogTables(tables.sizes, tables.axes, tuple(current))
        res = batched_tables(now, order, evidence, factor_marginals=True)
        log_z = res.log_z[1:]
        if not np.isfinite(log_z).all():
            bad = int(np.flatnonzero(~np.isfinite(log_z))[0])
            raise SpecError(
                f"fit_em: a data row {rows[bad].tolist()} has probability zero under the "
                f"current tables (a hard zero); start elsewhere (init) or set pseudo_count > 0"
            )
        history.append(float(np.dot(weights, log_z - res.log_z[0])) / n)
        if len(history) > 1 and abs(history[-1] - history[-2]) < tol:
            converged = True
            break
        expected = []
        for logm in res.log_factor_marginals:
            if logm is None:
                expected.append(None)
                continue
            expected.append(np.tensordot(weights, np.exp(logm[1:]), axes=1))
        current = _m_step(graph, tables, kind, current, expected, alpha, n, ipf_sweeps)
    fitted = rebuild(graph, current)
    last = LogTables(tables.sizes, tables.axes, tuple(current))
    res = batched_tables(last, order, evidence)
    ll = float(np.dot(weights, res.log_z[1:] - res.log_z[0])) / n
    return Fit(fitted, kind, iterations, converged, ll, tuple(history))


def _m_step(graph, tables, kind, current, expected, alpha, n, sweeps):
    if kind == "bayesian":
        out = []
        for f, axes, c in zip(graph.factors, tables.axes, expected):
            child = axes.index(graph.variable_index(f.scope[0]))
            out.append(cpt_from_counts(c, child, alpha))
        return out
    targets = []
    for c in expected:
        if c is None:
            targets.append(np.array(1.0))
            continue
        c = c + alpha
        targets.append(c / c.sum())
    learned, _, _ = ipf(graph, tables, current, targets, sweeps, 1e-12)
    return learned
