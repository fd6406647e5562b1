"""Particle contexts: every backend answers for the per-factor mixture.

The reference here is built independently of the backends' tables: each factor is
evaluated per particle through its per-assignment path and mixed by hand,
log Σ_p w_p exp(φ_f(x, c_p)), summed over factors, for every joint assignment.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pgm import Context, infer, score

BACKENDS = ["enumerate", "exact", "beam", "pyro"]


def _mixture_scores(graph, ctx: Context) -> tuple[np.ndarray, np.ndarray]:
    joint = np.array(list(itertools.product(*[range(s) for s in graph.sizes])))
    total = np.zeros(len(joint))
    logw = np.log(ctx.weights)
    for f in graph.factors:
        cols = joint[:, list(graph.scope_axes(f))]
        per_particle = []
        for p in range(ctx.num_particles):
            rows = np.repeat(ctx.matrix(f.context)[p : p + 1], len(joint), axis=0)
            per_particle.append(f.log_potentials(cols, rows) + logw[p])
        stacked = np.stack(per_particle)
        m = stacked.max(axis=0)
        total += m + np.log(np.exp(stacked - m).sum(axis=0))
    return joint, total


def _particles(seed: int) -> Context:
    rng = np.random.default_rng(seed)
    p = int(rng.integers(2, 5))
    return Context.particles(
        {"E": rng.uniform(0, 0.1, p), "B": rng.uniform(-1, 1, p)}, rng.uniform(0.1, 1.0, p)
    )


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.graphs(4)  # a quarter of the graphs (all kinds) keeps this quick
def test_particle_context_matches_the_mixture(graph_case, backend):
    graph, _, seed = graph_case
    ctx = _particles(seed)
    joint, total = _mixture_scores(graph, ctx)
    order = np.lexsort([joint[:, j] for j in range(joint.shape[1] - 1, -1, -1)] + [-total])[:3]
    options = {"width": graph.joint_size} if backend == "beam" else {}
    got = infer(graph, ctx, 3 if backend != "pyro" else 1, backend, **options)
    k = len(got)
    np.testing.assert_array_equal(got.indices, joint[order[:k]])
    np.testing.assert_allclose(got.log_potentials, total[order[:k]], atol=1e-5)


@pytest.mark.graphs(5)
def test_score_of_particles_is_the_mixture(graph_case):
    graph, _, seed = graph_case
    ctx = _particles(seed)
    joint, total = _mixture_scores(graph, ctx)
    for i in (0, len(joint) // 2, len(joint) - 1):
        assert score(graph, graph.assignment_of(joint[i]), ctx) == pytest.approx(total[i], abs=1e-5)


@pytest.mark.graphs(4)
def test_one_particle_equals_the_point_value(graph_case):
    graph, context, seed = graph_case
    point = infer(graph, context, 3, "exact")
    single = infer(graph, Context.particles({k: [v] for k, v in context.items()}), 3, "exact")
    np.testing.assert_array_equal(point.indices, single.indices)
    np.testing.assert_allclose(point.log_potentials, single.log_potentials, atol=1e-12)


@pytest.mark.graphs(4)
def test_duplicated_particles_change_nothing(graph_case):
    graph, context, seed = graph_case
    twice = Context.particles({k: [v, v] for k, v in context.items()}, [0.3, 0.7])
    a = infer(graph, context, 3, "exact")
    b = infer(graph, twice, 3, "exact")
    np.testing.assert_array_equal(a.indices, b.indices)
    np.testing.assert_allclose(a.log_potentials, b.log_potentials, atol=1e-9)
