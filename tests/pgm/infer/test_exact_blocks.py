"""`exact` on graphs large enough for its streamed paths: buckets computed in row blocks
of the separator (never the whole product), and k-list merges split off as products of
their own. Each compared with `enumerate`, with and without hard zeros and evidence."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from pgm_test_helpers import assert_same_candidates, kbest_plan_of

from pgm import FactorGraph, TabularFactor, Variable, infer
from pgm.infer.kbest_plan import BLOCK_ENTRIES


def _dense(n, states, seed, zeros=0.0):
    """Every pair of ``n`` variables joined: eliminating the first builds a clique of
    states**n entries (13**5 = 371,293 > BLOCK_ENTRIES)."""
    rng = np.random.default_rng(seed)
    names = [f"x{i}" for i in range(n)]
    factors = []
    for a, b in itertools.combinations(names, 2):
        table = rng.normal(size=(states, states))
        table[rng.random(size=table.shape) < zeros] = -np.inf
        factors.append(TabularFactor(f"f{a}{b}", [a, b], table))
    return FactorGraph([Variable(x, list(range(states))) for x in names], factors)


@pytest.mark.parametrize("k", [1, 5, 16])
def test_a_bucket_computed_in_row_blocks_equals_enumerate(k):
    graph = _dense(5, 13, seed=0)
    first = kbest_plan_of(graph, k)[1].buckets[0]
    assert first.blocks is not None  # the streamed path is the one under test
    assert 13**5 > BLOCK_ENTRIES
    assert_same_candidates(infer(graph, None, k, "exact"), infer(graph, None, k, "enumerate"))


@pytest.mark.parametrize("k", [1, 5])
def test_row_blocks_with_hard_zeros_and_evidence_equal_enumerate(k):
    graph = _dense(6, 13, seed=1, zeros=0.3)
    seen = {"x2": 4}
    assert kbest_plan_of(graph, k, seen)[1].buckets[0].blocks is not None
    got = infer(graph, None, k, "exact", evidence=seen)
    assert_same_candidates(got, infer(graph, None, k, "enumerate", evidence=seen))
    assert np.all(np.isfinite(got.log_potentials))


def _star_with_a_triangle(seed):
    """A hub ``c`` with eight leaves (each eliminated into a k-list over ``c``) and one
    factor joining it to ``d`` and ``e``: the leaves' lists are merged over ``c`` alone,
    a strict part of the hub's clique {c, d, e}."""
    rng = np.random.default_rng(seed)
    variables = [Variable("c", list(range(8))), Variable("d", list(range(4)))]
    variables += [Variable("e", list(range(4)))]
    variables += [Variable(f"l{i}", [0, 1, 2]) for i in range(8)]
    factors = [TabularFactor("cde", ["c", "d", "e"], rng.normal(size=(8, 4, 4)))]
    factors += [TabularFactor(f"cl{i}", ["c", f"l{i}"], rng.normal(size=(8, 3))) for i in range(8)]
    return FactorGraph(variables, factors)


@pytest.mark.parametrize("k", [2, 5, 16])
def test_kbest_merges_split_off_as_products_equal_enumerate(k):
    graph = _star_with_a_triangle(3)
    plan = kbest_plan_of(graph, k)[1]
    products = [b for b in plan.buckets if b.var < 0]
    assert products and all(len(b.listed) <= 2 for b in products)  # two slots a code
    assert_same_candidates(infer(graph, None, k, "exact"), infer(graph, None, k, "enumerate"))


@pytest.mark.parametrize("k", [3, 5, 16])
def test_wide_lists_that_run_out_of_possible_entries_equal_enumerate(k):
    # 20-state variables and tables mostly hard zeros: the max-out rows (20 × k entries)
    # are searched by rounds of argmax, and many hold fewer than k possible entries
    rng = np.random.default_rng(7)
    variables = [Variable(f"v{i}", list(range(20))) for i in range(4)]
    factors = []
    for i in range(3):
        table = rng.normal(size=(20, 20))
        table[rng.random(size=table.shape) < 0.9] = -np.inf
        factors.append(TabularFactor(f"p{i}", [f"v{i}", f"v{i + 1}"], table))
    graph = FactorGraph(variables, factors)
    got, want = infer(graph, None, k, "exact"), infer(graph, None, k, "enumerate")
    assert_same_candidates(got, want)
    assert len(got) == k and np.all(np.isfinite(got.log_potentials))
