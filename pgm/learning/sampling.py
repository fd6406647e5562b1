"""``sample_data(graph, n, seed)``: data sets drawn from a graph.

A Bayesian network of tables (one conditional table per variable, acyclic:
:func:`pgm.formats.potentials.check_cpts`) is sampled ancestrally: variables in a
topological order, each drawn for all ``n`` rows at once from its conditional table's
column at the parents' drawn values (inverse CDF of one uniform per row). Any other
graph is sampled exactly through the sum-product chain of conditionals that the
``sample`` backend uses (:func:`pgm.infer.sample.draw_samples`), within the memory
budget. Both are seeded by ``seed`` (numpy Generator).
"""

from __future__ import annotations

from collections.abc import Mapping

import networkx as nx
import numpy as np

from pgm.context import Context
from pgm.errors import ImpossibleEvidenceError, SpecError
from pgm.formats.potentials import check_cpts
from pgm.graph import FactorGraph
from pgm.infer.budget import DEFAULT_MEMORY_BUDGET, check_budget
from pgm.infer.sample import draw_samples
from pgm.infer.sum_product import eliminate
from pgm.tables import evaluate

__all__ = ["is_bayesian", "sample_data"]


def is_bayesian(graph: FactorGraph) -> bool:
    """Whether ``graph`` is a Bayesian network of tables (see :func:`check_cpts`)."""
    try:
        check_cpts(graph, "sample_data")
    except SpecError:
        return False
    return True


def sample_data(
    graph: FactorGraph,
    n: int,
    seed: int = 0,
    context: Context | Mapping[str, float] | None = None,
    *,
    memory_budget: int = DEFAULT_MEMORY_BUDGET,
) -> np.ndarray:
    """``n`` independent samples of ``graph``: value indices ``(n, num_variables)``.

    Columns follow ``graph.variable_names``. Ancestral for a Bayesian network of tables,
    else exact by elimination (refused beyond ``memory_budget``, like ``marginals``).
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise SpecError(f"sample_data: n must be a non-negative integer, got {n!r}")
    rng = np.random.default_rng(seed)
    if context is None and is_bayesian(graph):
        return _ancestral(graph, n, rng)
    tables = evaluate(graph, context)
    order = graph.elimination_order()
    check_budget("sample_data", tables, order, 1, memory_budget, graph)
    elim = eliminate(tables, order)
    if not np.isfinite(elim.log_z):
        raise ImpossibleEvidenceError("sample_data: the graph has probability zero everywhere")
    return draw_samples(elim, len(graph.sizes), graph.sizes, n, rng)


def _ancestral(graph: FactorGraph, n: int, rng: np.random.Generator) -> np.ndarray:
    names = graph.variable_names
    index = {name: i for i, name in enumerate(names)}
    cpt = {f.scope[0]: f for f in graph.factors}
    dag = nx.DiGraph()
    dag.add_nodes_from(names)
    dag.add_edges_from((p, f.scope[0]) for f in graph.factors for p in f.scope[1:])
    out = np.zeros((n, len(names)), dtype=np.intp)
    for name in nx.lexicographical_topological_sort(dag, key=index.__getitem__):
        f = cpt[name]
        probs = np.exp(f.log_potential)  # (child, *parents)
        probs = probs / probs.sum(axis=0, keepdims=True)  # files hold sums of 1 ± 1e-7
        if f.scope[1:]:
            cols = probs[(slice(None), *(out[:, index[p]] for p in f.scope[1:]))]  # (child, n)
        else:
            cols = np.broadcast_to(probs[:, None], (probs.shape[0], n))
        cdf = np.cumsum(cols, axis=0)
        u = rng.random(n)
        drawn = (u[None, :] >= cdf).sum(axis=0)
        out[:, index[name]] = np.minimum(drawn, probs.shape[0] - 1)
    return out
