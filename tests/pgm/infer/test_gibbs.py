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


def _grid(rows, cols, states, seed=0):
    rng = np.random.default_rng(seed)
    name = "v{}_{}".format
    variables = [
        Variable(name(r, c), list(range(states))) for r in range(rows) for c in range(cols)
    ]
    factors = [
        TabularFactor(
            f"f{r}_{c}_{d}", [name(r, c), name(r + dr, c + dc)], rng.normal(size=(states, states))
        )
        for r in range(rows)
        for c in range(cols)
        for d, (dr, dc) in enumerate([(0, 1), (1, 0)])
        if r + dr < rows and c + dc < cols
    ]
    return FactorGraph(variables, factors)


def test_sample_serves_a_graph_beyond_the_budget_with_gibbs():
    graph = _grid(20, 20, 4)  # induced width ≈ 20: 4**21 entries, beyond 2 GB
    with pytest.raises(MemoryBudgetError, match="'sample' \\(Gibbs sampling"):
        infer(graph, None, 1, "exact")
    got = infer(graph, None, 3, "sample", num_samples=200, seed=1)
    assert got.stats["method"] == "gibbs" and len(got) == 3
    assert np.all(np.isfinite(got.log_potentials))
    again = infer(graph, None, 3, "sample", num_samples=200, seed=1)
    np.testing.assert_array_equal(got.indices, again.indices)  # seeded
    with pytest.raises(MemoryBudgetError):
        infer(graph, None, 1, "sample", method="exact")


#: the 400-variable grid whose Gibbs marginals are checked: 10 x 40 binary variables
#: (induced width 14 along min-fill: 2**15 entries), exact within the default budget and
#: refused below BUDGET, so ``sample`` and ``marginals(method="sample")`` run Gibbs
BUDGET = 100_000


def test_gibbs_marginals_of_a_400_variable_grid_are_within_0_1_of_the_exact_ones():
    graph = _grid(10, 40, 2)
    with pytest.raises(MemoryBudgetError, match="'sample' \\(Gibbs sampling"):
        marginals(graph, memory_budget=BUDGET)
    exact = marginals(graph)  # sum-product elimination, 2**15-entry tables
    m = marginals(graph, method="sample", num_samples=2000, seed=0, memory_budget=BUDGET)
    assert m.stats["sampler"] == "gibbs" and len(m.probs) == 400
    assert all(abs(p.sum() - 1) < 1e-12 for p in m.probs.values())
    errors = np.array([abs(m.probs[v][0] - exact.probs[v][0]) for v in exact.probs])
    # 2000 draws = 64 chains x 31-32 sweeps after 20 of burn-in: correlated, so looser
    # than 2000 independent draws (standard error <= 0.011); measured with seeds 0, 1, 2:
    # max 0.061, 0.077, 0.052, mean 0.0086, 0.0082, 0.0086. Stated tolerance: every
    # marginal within 0.1 of the exact one, their mean within 0.02
    assert errors.max() <= 0.1, errors.max()
    assert errors.mean() <= 0.02, errors.mean()


def test_gibbs_never_enters_a_hard_zero():
    from pgm.formats import load_network

    asia = load_network("asia")
    got = infer(asia, None, 5, "sample", method="gibbs", evidence={"either": "yes"}, seed=2)
    assert got.stats["method"] == "gibbs"
    for a in got.assignments:
        assert a["tub"] == "yes" or a["lung"] == "yes"
