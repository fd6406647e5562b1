"""Maximum likelihood (with a Dirichlet / Laplace prior) of the tables, from complete data.

- A Bayesian network of tables (``kind="bayesian"``; ``"auto"`` picks it when the graph is
  one, :func:`pgm.formats.potentials.check_cpts`): each conditional table is
  ``P(x | pa) = (N(x, pa) + α) / (N(pa) + α·|x|)`` with ``α = pseudo_count`` (0: plain MLE,
  1: Laplace / K2). A parent configuration seen in no row (and ``α = 0``) gets the uniform
  column, as pgmpy's ``MaximumLikelihoodEstimator`` does.
- Any other graph of tables (``kind="markov"``): the maximum-likelihood tables match
  the data's marginal over every factor's scope (the moment conditions of the
  exponential family). They are found by iterative proportional fitting: factor by
  factor, ``φ_f += log p̂_f − log p_f`` with ``p_f`` the model's exact marginal of the
  scope (one elimination each, :func:`pgm.infer.batched.batched_tables`), until no
  marginal differs from the data's by more than ``tol``. ``p̂_f`` is smoothed as above:
  ``(N(x_f) + α) / (N + α·|x_f|)``. The tables are identified only up to the usual
  constants (the distribution is).

Both refuse rows with missing values (use :func:`pgm.learning.fit_em`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pgm.errors import SpecError
from pgm.factors import TabularFactor
from pgm.formats.potentials import check_cpts
from pgm.graph import FactorGraph
from pgm.infer.batched import batched_tables
from pgm.learning.data import MISSING, as_matrix, check_tables_only
from pgm.tables import LogTables, evaluate

__all__ = ["KINDS", "Fit", "counts", "fit_mle", "ipf", "rebuild"]

KINDS = ("auto", "bayesian", "markov")


@dataclass(frozen=True, eq=False)
class Fit:
    """A learned graph and how the fit went.

    | field          | type                | meaning                                        |
    |----------------|---------------------|------------------------------------------------|
    | graph          | FactorGraph         | same variables, factor names and scopes; the   |
    |                |                     | learned tables                                 |
    | kind           | str                 | ``"bayesian"`` or ``"markov"``                 |
    | iterations     | int                 | sweeps (IPF) or EM iterations; 1 for BN MLE    |
    | converged      | bool                | the stopping test was met within ``max_iter``  |
    | log_likelihood | float               | mean log-likelihood per row of the data (nats) |
    |                |                     | under the learned graph (observed part)        |
    | history        | tuple of floats     | EM: the mean log-likelihood per iteration      |
    """

    graph: FactorGraph
    kind: str
    iterations: int
    converged: bool
    log_likelihood: float
    history: tuple[float, ...] = ()


def counts(
    matrix: np.ndarray, axes: tuple[int, ...], sizes: tuple[int, ...], weights=None
) -> np.ndarray:
    """Counts (shape: the sizes of ``axes``) of the rows' values on ``axes`` (complete)."""
    shape = tuple(sizes[a] for a in axes)
    if not axes:
        return np.array(float(matrix.shape[0] if weights is None else np.sum(weights)))
    flat = np.ravel_multi_index(tuple(matrix[:, a] for a in axes), shape)
    return np.bincount(flat, weights=weights, minlength=int(np.prod(shape))).reshape(shape)


def _check_prior(pseudo_count: object) -> float:
    ok = isinstance(pseudo_count, (int, float)) and not isinstance(pseudo_count, bool)
    if not ok or not np.isfinite(pseudo_count) or pseudo_count < 0:
        raise SpecError(f"pseudo_count must be a finite number ≥ 0, got {pseudo_count!r}")
    return float(pseudo_count)


def resolve_kind(graph: FactorGraph, kind: str, who: str) -> str:
    if kind not in KINDS:
        raise SpecError(f"{who}: kind must be one of {list(KINDS)}, got {kind!r}")
    if kind == "auto":
        try:
            check_cpts(graph, who)
        except SpecError:
            return "markov"
        return "bayesian"
    if kind == "bayesian":
        check_cpts(graph, who)
    return kind


def cpt_from_counts(c: np.ndarray, child_axis: int, alpha: float) -> np.ndarray:
    """log of the normalised columns of ``c + alpha`` over ``child_axis`` (empty: uniform)."""
    c = c + alpha
    total = c.sum(axis=child_axis, keepdims=True)
    p = np.where(total > 0, c / np.where(total > 0, total, 1.0), 1.0 / c.shape[child_axis])
    with np.errstate(divide="ignore"):
        return np.log(p)


def rebuild(graph: FactorGraph, sorted_tables: list[np.ndarray]) -> FactorGraph:
    """``graph`` with each factor's table replaced (given over its sorted axes)."""
    factors = []
    for f, t in zip(graph.factors, sorted_tables):
        axes = graph.scope_axes(f)
        perm = sorted(range(len(axes)), key=axes.__getitem__)  # scope position of sorted k
        table = np.transpose(t, np.argsort(perm)) if len(axes) > 1 else t
        factors.append(TabularFactor(f.name, f.scope, np.ascontiguousarray(table)))
    return FactorGraph(graph.variables, factors, graph.contexts)


def _complete(graph: FactorGraph, data: object, who: str) -> np.ndarray:
    matrix = as_matrix(graph, data)
    missing = (matrix == MISSING).any(axis=0)
    if missing.any():
        name = graph.variable_names[int(np.flatnonzero(missing)[0])]
        raise SpecError(
            f"{who}: column {name!r} has missing values; use pgm.learning.fit_em "
            f"for data with missing values or hidden variables"
        )
    if matrix.shape[0] == 0:
        raise SpecError(f"{who}: the data has no rows")
    return matrix


def fit_mle(
    graph: FactorGraph,
    data: object,
    *,
    pseudo_count: float = 0.0,
    kind: str = "auto",
    max_iter: int = 200,
    tol: float = 1e-6,
) -> Fit:
    """The tables of ``graph`` (its structure) fitted to complete ``data`` (see
    :mod:`pgm.learning.data`). ``max_iter`` / ``tol`` bound IPF (Markov graphs only)."""
    check_tables_only(graph, "fit_mle")
    alpha = _check_prior(pseudo_count)
    kind = resolve_kind(graph, kind, "fit_mle")
    matrix = _complete(graph, data, "fit_mle")
    tables = evaluate(graph, None)
    if kind == "bayesian":
        learned = []
        for f, axes in zip(graph.factors, tables.axes):
            child = graph.variable_index(f.scope[0])
            c = counts(matrix, axes, graph.sizes)
            learned.append(cpt_from_counts(c, axes.index(child), alpha))
        fitted = rebuild(graph, learned)
        return Fit(fitted, kind, 1, True, _mean_ll(fitted, matrix))
    targets = []
    for axes in tables.axes:
        c = counts(matrix, axes, graph.sizes) + alpha
        targets.append(c / c.sum())
    start = [np.zeros_like(t, dtype=np.float64) for t in tables.tables]
    learned, sweeps, converged = ipf(graph, tables, start, targets, max_iter, tol)
    fitted = rebuild(graph, learned)
    return Fit(fitted, kind, sweeps, converged, _mean_ll(fitted, matrix))


def _factor_marginals(graph: FactorGraph, tables: LogTables) -> list[np.ndarray]:
    order = graph.elimination_order()
    none = np.full((1, len(tables.sizes)), MISSING, dtype=np.intp)
    res = batched_tables(tables, order, none, factor_marginals=True)
    return [np.exp(m[0]) if m is not None else np.array(1.0) for m in res.log_factor_marginals]


def ipf(
    graph: FactorGraph,
    tables: LogTables,
    start: list[np.ndarray],
    targets: list[np.ndarray],
    max_iter: int,
    tol: float,
) -> tuple[list[np.ndarray], int, bool]:
    """Iterative proportional fitting of ``start`` (sorted-axes tables) to ``targets``.

    Returns the tables, the sweeps run and whether every factor marginal was within
    ``tol`` (max abs difference) of its target before the last sweep.
    """
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise SpecError(f"max_iter must be a positive integer, got {max_iter!r}")
    if not isinstance(tol, (int, float)) or isinstance(tol, bool) or not tol > 0:
        raise SpecError(f"tol must be a positive number, got {tol!r}")
    current = [np.array(t, dtype=np.float64) for t in start]
    with np.errstate(divide="ignore"):
        log_targets = [np.log(t) for t in targets]
    sizes, axes = tables.sizes, tables.axes
    sweep = 0
    for sweep in range(1, max_iter + 1):
        model = _factor_marginals(graph, LogTables(sizes, axes, tuple(current)))
        gap = max((float(np.abs(m - t).max()) for m, t in zip(model, targets)), default=0.0)
        if gap < tol:
            return current, sweep - 1, True
        for f in range(len(current)):
            if not axes[f]:
                continue
            if f:  # the first factor uses the sweep's marginals
                model[f] = _factor_marginals(graph, LogTables(sizes, axes, tuple(current)))[f]
            with np.errstate(divide="ignore", invalid="ignore"):
                step = log_targets[f] - np.log(model[f])
            current[f] = np.where(
                targets[f] > 0, current[f] + np.where(model[f] > 0, step, 0.0), -np.inf
            )
    return current, sweep, False


def _mean_ll(graph: FactorGraph, matrix: np.ndarray) -> float:
    from pgm.learning.metrics import log_likelihood

    return log_likelihood(graph, matrix) / matrix.shape[0]
