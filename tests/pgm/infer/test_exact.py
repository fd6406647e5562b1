from __future__ import annotations

import numpy as np
import pytest

from pgm import FactorGraph, TabularFactor, Variable, infer

TOP_K = (1, 5, 16)


@pytest.mark.parametrize("top_k", TOP_K, ids=lambda k: f"top{k}")
def test_exact_equals_enumerate(graph_case, top_k):
    graph, context, _ = graph_case
    want = infer(graph, context, top_k, "enumerate")
    got = infer(graph, context, top_k, "exact")
    assert len(got) == len(want) == min(top_k, graph.joint_size)
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-6, rtol=0)
    np.testing.assert_allclose(got.probs, want.probs, atol=1e-9)


def test_exact_returns_the_whole_joint_when_k_exceeds_it():
    graph = FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", [0, 1])],
        [TabularFactor("ab", ["a", "b"], [[0.0, 1.0], [2.0, -1.0], [0.5, 0.25]])],
    )
    got = infer(graph, None, 50, "exact")
    want = infer(graph, None, 50, "enumerate")
    assert len(got) == 6
    np.testing.assert_array_equal(got.indices, want.indices)
    assert got.probs.sum() == pytest.approx(1.0)


def test_ties_are_broken_the_same_way_and_deterministically():
    # integer tables: many equal totals; ranks below the k-th total are fixed, the k-th
    # total's group may differ in membership, but the totals must agree.
    rng = np.random.default_rng(3)
    variables = [Variable(f"v{i}", [0, 1, 2]) for i in range(5)]
    factors = [
        TabularFactor(f"p{i}", [f"v{i}", f"v{i + 1}"], rng.integers(0, 3, size=(3, 3)))
        for i in range(4)
    ]
    graph = FactorGraph(variables, factors)
    want = infer(graph, None, 10, "enumerate")
    got = infer(graph, None, 10, "exact")
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-12)
    strictly_above = want.log_potentials > want.log_potentials[-1]
    np.testing.assert_array_equal(got.indices[strictly_above], want.indices[strictly_above])
    # within equal totals the order is lexicographic in the value indices
    for a, b, la, lb in zip(
        got.indices, got.indices[1:], got.log_potentials, got.log_potentials[1:]
    ):
        if la == lb:
            assert tuple(a) < tuple(b)
    again = infer(graph, None, 10, "exact")
    np.testing.assert_array_equal(again.indices, got.indices)


def test_chain_elimination_stays_within_largest_factor_times_k():
    sizes = [6] * 8
    rng = np.random.default_rng(0)
    variables = [Variable(f"v{i}", list(range(s))) for i, s in enumerate(sizes)]
    factors = [
        TabularFactor(f"p{i}", [f"v{i}", f"v{i + 1}"], rng.normal(size=(6, 6))) for i in range(7)
    ]
    graph = FactorGraph(variables, factors)
    result = infer(graph, None, 16, "exact")
    # a max-out over a 6x6 table with k lists gives at most 36 * 16 entries before truncation
    assert result.stats["largest_table"] <= 36 * 16
    assert len(result) == 16


def test_exact_serves_a_long_chain_that_no_array_could_hold():
    rng = np.random.default_rng(1)
    n = 90
    variables = [Variable(f"v{i}", [0, 1, 2]) for i in range(n)]
    factors = [
        TabularFactor(f"p{i}", [f"v{i}", f"v{i + 1}"], rng.normal(size=(3, 3)))
        for i in range(n - 1)
    ]
    graph = FactorGraph(variables, factors)
    got = infer(graph, None, 3, "exact")
    # Viterbi by hand (max-sum dynamic programme) for the best total
    best = np.zeros(3)
    for f in factors:
        best = (best[:, None] + f.log_potential).max(axis=0)
    assert got.log_potentials[0] == pytest.approx(best.max())
    assert np.all(np.diff(got.log_potentials) <= 0) and len(got) == 3
