"""Gibbs sampling: what `sample` does beyond the memory budget."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint

from pgm import FactorGraph, MemoryBudgetError, TabularFactor, Variable, evaluate, infer, marginals
from pgm.infer.gibbs import gibbs_samples


@pytest.mark.graphs(10)
def test_gibbs_frequencies_follow_the_distribution(graph_case):
    graph, context, seed = graph_case
    tables = evaluate(graph, context)
    joint = brute_force_joint(tables)
    p = np.exp(joint - joint.max())
    p /= p.sum()
    start = np.array(np.unravel_index(np.argmax(joint), joint.shape))
    draws = gibbs_samples(tables, start, 30_000, np.random.default_rng(seed))
    for v in range(len(graph.variables)):
        want = p.sum(axis=tuple(a for a in range(p.ndim) if a != v))
        got = np.bincount(draws[:, v], minlength=graph.sizes[v]) / len(draws)
        # correlated draws (64 chains): a looser bound than independent ones would need
        np.testing.assert_allclose(got, want, atol=0.04)


def _big_grid(n=20, states=4):  # induced width ≈ 20: 4**21 entries, beyond 2 GB
    rng = np.random.default_rng(0)
    name = "v{}_{}".format
    variables = [Variable(name(r, c), list(range(states))) for r in range(n) for c in range(n)]
    factors = [
        TabularFactor(
            f"f{r}_{c}_{d}", [name(r, c), name(r + dr, c + dc)], rng.normal(size=(states, states))
        )
        for r in range(n)
        for c in range(n)
        for d, (dr, dc) in enumerate([(0, 1), (1, 0)])
        if r + dr < n and c + dc < n
    ]
    return FactorGraph(variables, factors)


def test_sample_serves_a_graph_beyond_the_budget_with_gibbs():
    graph = _big_grid()
    with pytest.raises(MemoryBudgetError, match="'sample' \\(Gibbs sampling"):
        infer(graph, None, 1, "exact")
    got = infer(graph, None, 3, "sample", num_samples=200, seed=1)
    assert got.stats["method"] == "gibbs" and len(got) == 3
    assert np.all(np.isfinite(got.log_potentials))
    again = infer(graph, None, 3, "sample", num_samples=200, seed=1)
    np.testing.assert_array_equal(got.indices, again.indices)  # seeded
    with pytest.raises(MemoryBudgetError):
        infer(graph, None, 1, "sample", method="exact")
    m = marginals(graph, method="sample", num_samples=200, seed=0)
    assert m.stats["sampler"] == "gibbs" and len(m.probs) == 400
    assert all(abs(p.sum() - 1) < 1e-12 for p in m.probs.values())


def test_gibbs_never_enters_a_hard_zero():
    from pgm.formats import load_network

    asia = load_network("asia")
    got = infer(asia, None, 5, "sample", method="gibbs", evidence={"either": "yes"}, seed=2)
    assert got.stats["method"] == "gibbs"
    for a in got.assignments:
        assert a["tub"] == "yes" or a["lung"] == "yes"
