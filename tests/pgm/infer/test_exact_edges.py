"""`exact` on the shapes that take its rarer paths: products of two k-lists (a star),
one-value variables (k-lists of length 1 inside a product), variables no factor covers,
and the statistics it reports. Each compared with `enumerate`."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from pgm import FactorGraph, TabularFactor, Variable
from pgm.infer import infer


def _star(rng, leaves=3, centre=3, leaf=4):
    variables = [Variable("c", list(range(centre)))]
    variables += [Variable(f"l{i}", list(range(leaf))) for i in range(leaves)]
    factors = [
        TabularFactor(f"f{i}", ["c", f"l{i}"], rng.normal(size=(centre, leaf)))
        for i in range(leaves)
    ]
    return FactorGraph(variables, factors)


@pytest.mark.parametrize("k", [1, 4, 9])
def test_a_star_multiplies_k_lists_and_truncates_each_product_to_k(k):
    graph = _star(np.random.default_rng(5), leaves=5)
    got = infer(graph, None, k, "exact")
    ref = infer(graph, None, k, "enumerate")
    np.testing.assert_array_equal(got.indices, ref.indices)
    # leaves are maxed out into k-lists over c, merged pairwise at c and truncated to k
    # after each merge: no array exceeds the largest factor (3 x 4) times k (SPEC §9);
    # without the truncation the lists would grow 4-fold per leaf
    assert got.stats["largest_table"] <= 3 * 4 * k


def _with_one_value_and_free_variables(rng):
    # "one" is eliminated first into a 1-long list over a, which then meets the k-lists
    # that b and c leave over a: a product of a 1-long list with a longer one
    variables = [
        Variable("one", ["only"]),
        Variable("a", [0, 1, 2]),
        Variable("b", [0, 1]),
        Variable("c", [0, 1, 2]),
        Variable("free", [10, 11, 12]),  # in no factor: every value scores 0
    ]
    factors = [
        TabularFactor("oa", ["one", "a"], rng.normal(size=(1, 3))),
        TabularFactor("ab", ["a", "b"], rng.normal(size=(3, 2))),
        TabularFactor("ac", ["a", "c"], rng.normal(size=(3, 3))),
    ]
    return FactorGraph(variables, factors)


@pytest.mark.parametrize("k", [1, 2, 5, 54])
def test_one_value_and_uncovered_variables_are_searched_exactly(k):
    graph = _with_one_value_and_free_variables(np.random.default_rng(2))
    got = infer(graph, None, k, "exact")
    ref = infer(graph, None, k, "enumerate")
    np.testing.assert_array_equal(got.indices, ref.indices)
    np.testing.assert_allclose(got.log_potentials, ref.log_potentials)
    # the uncovered variable scores 0: ties broken by the smaller value index
    assert got.assignments[0]["free"] == 10
    assert all(a["one"] == "only" for a in got.assignments)
    assert len(got) == k  # 54 = every joint state


def test_stats_report_the_elimination_order_and_the_peak_array():
    graph = _star(np.random.default_rng(0))
    result = infer(graph, None, 4, "exact")
    order = [graph.variables[i].name for i in graph.elimination_order()]
    assert result.stats["elimination_order"] == order
    assert sorted(order) == ["c", "l0", "l1", "l2"]
    assert order == ["l0", "l1", "c", "l2"]  # min-fill's ties: declaration order
    # by hand: l0 and l1 each leave a 4-list over c (3 x 4 entries, as their 3 x 4
    # tables); c's bucket spans (c, l2), 3 x 4 states: the two lists are merged over c
    # (8 pairs (i+1)(j+1) <= 4 per state, 24 entries) and cut to 4, then added to the
    # (c, l2) table: 12 states x a 4-list = 48 entries, the largest array of the search
    # (untruncated merges would give 12 x 8 = 96; k-lists kept over the leaves' values,
    # 12 x 16 = 192)
    assert result.stats["largest_table"] == 48
    assert infer(graph, None, 1, "exact").stats["largest_table"] == 12  # the tables alone


def test_disconnected_components_are_combined_and_truncated_to_k():
    # three independent pairs: their k-lists are multiplied at the end, each product
    # truncated to k (without the truncation the last list would hold k^3 entries)
    rng = np.random.default_rng(4)
    variables = [Variable(f"v{i}", [0, 1, 2]) for i in range(6)]
    factors = [
        TabularFactor(f"p{i}", [f"v{2 * i}", f"v{2 * i + 1}"], rng.normal(size=(3, 3)))
        for i in range(3)
    ]
    graph = FactorGraph(variables, factors)
    got = infer(graph, None, 4, "exact")
    ref = infer(graph, None, 4, "enumerate")
    np.testing.assert_array_equal(got.indices, ref.indices)
    assert len(got) == 4
    assert got.stats["largest_table"] <= max(9 * 4, 4 * 4)


def test_only_pairs_within_the_rank_bound_are_merged():
    # the lazy merge of two sorted k-lists looks only at (i + 1)(j + 1) <= k
    pi, pj = importlib.import_module("pgm.infer.kbest_plan").pairs(4, 3, 4)
    got = sorted(zip(pi.tolist(), pj.tolist()))
    assert got == [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (2, 0), (3, 0)]
