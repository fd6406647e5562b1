"""Backend-independent score of an assignment: the sum of its factors' log-potentials."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pgm.context import Context
from pgm.graph import FactorGraph
from pgm.tables import check_context, mix_particles
from pgm.variables import Value

__all__ = ["score"]


def score(
    graph: FactorGraph,
    assignment: Mapping[str, Value],
    context: Context | Mapping[str, float] | None = None,
) -> float:
    """Total log-potential (nats) of a complete ``assignment`` at ``context``.

    Evaluates each factor directly on the assignment (the factors' per-assignment path,
    not the backends' tables). Particle contexts are mixed per factor, as the backends
    do: ``Σ_f log Σ_p w_p exp(φ_f(x, c_p))``.
    """
    ctx = check_context(graph, context)
    idx = graph.indices_of(assignment)
    total = 0.0
    for f in graph.factors:
        scoped = idx[list(graph.scope_axes(f))]
        rows = np.repeat(scoped[None, :], ctx.num_particles, axis=0)
        per_particle = f.log_potentials(rows, ctx.matrix(f.context))
        total += float(mix_particles(per_particle, ctx.weights))
    return total
