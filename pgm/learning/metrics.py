"""How well a learned graph fits: the data's log-likelihood and the KL divergence to the truth."""

from __future__ import annotations

import numpy as np

from pgm.errors import SpecError
from pgm.graph import FactorGraph
from pgm.infer.batched import batched_tables
from pgm.learning.data import MISSING, as_matrix
from pgm.tables import evaluate

__all__ = ["kl_divergence", "log_likelihood"]


def log_likelihood(graph: FactorGraph, data: object) -> float:
    """Σ_rows log p(observed part of the row) under ``graph`` (nats; ``-inf`` if a row is
    impossible). Complete rows are scored directly; rows with missing values are grouped
    (identical rows once) and answered in one batched pass."""
    matrix = as_matrix(graph, data)
    tables = evaluate(graph, None)
    order = graph.elimination_order()
    partial = (matrix == MISSING).any(axis=1)
    rows, weights = np.unique(matrix[partial], axis=0, return_counts=True)
    none = np.full((1, matrix.shape[1]), MISSING, dtype=np.intp)
    log_z = batched_tables(tables, order, np.concatenate([none, rows])).log_z
    complete = float(tables.score(matrix[~partial]).sum())  # log p(x) = score(x) − log Z
    return complete + float(np.dot(weights, log_z[1:])) - matrix.shape[0] * float(log_z[0])


def kl_divergence(p: FactorGraph, q: FactorGraph) -> float:
    """KL(p ‖ q) in nats, exact, for two graphs of tables over the same variables whose
    factors span the same scopes in the same order (e.g. a network and its re-learned
    copy): ``Σ_f E_p[φ^p_f − φ^q_f] − log Z_p + log Z_q``, with the expectations from p's
    exact factor marginals. ``inf`` when q gives probability zero where p does not."""
    if p.sizes != q.sizes or p.variable_names != q.variable_names:
        raise SpecError("kl_divergence: the graphs have different variables")
    tp, tq = evaluate(p, None), evaluate(q, None)
    if tp.axes != tq.axes:
        raise SpecError(
            "kl_divergence: the graphs' factors span different scopes (same structure needed)"
        )
    order = p.elimination_order()
    none = np.full((1, len(p.sizes)), MISSING, dtype=np.intp)
    rp = batched_tables(tp, order, none, factor_marginals=True)
    log_zq = float(batched_tables(tq, q.elimination_order(), none).log_z[0])
    total = -float(rp.log_z[0]) + log_zq
    for f, logm in enumerate(rp.log_factor_marginals):
        if logm is None:
            total += float(tp.tables[f]) - float(tq.tables[f])
            continue
        pm = np.exp(logm[0])
        a, b = np.asarray(tp.tables[f]), np.asarray(tq.tables[f])
        if ((pm > 0) & ~np.isfinite(b)).any():
            return float("inf")
        with np.errstate(invalid="ignore"):
            total += float(np.where(pm > 0, pm * (a - b), 0.0).sum())
    return max(total, 0.0) if abs(total) < 1e-12 else total
