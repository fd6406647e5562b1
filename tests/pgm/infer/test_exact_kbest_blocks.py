"""`exact` on the paths its other tests leave out: blocks with outer rows (a separator
row of the clique split over several dimensions), k-list merges wide enough to be
searched by argmax rounds, ties across wide rows, back-pointer codes of more than one
64-bit group, a machine that runs out of memory within the budget, the option's
validation, the statistics it reports, and :func:`kbest_max_product` called directly on
graphs with nothing possible. Answers compared with `enumerate` or, where the joint is
too large for it, with the top-2 computed by hand from the graph's independence."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from pgm_test_helpers import assert_same_candidates, kbest_plan_of

from pgm import FactorGraph, MemoryBudgetError, SpecError, TabularFactor, Variable, evaluate, infer
from pgm.infer import Exact, search
from pgm.infer.exact import kbest_max_product
from pgm.infer.kbest_plan import BLOCK_ENTRIES


def _dense(sizes, seed, zeros=0.0):
    """Every pair of variables joined; ``sizes`` name -> states, in declaration order
    (min-fill ties go to the first declared, so the first is eliminated first)."""
    rng = np.random.default_rng(seed)
    variables = [Variable(n, list(range(s))) for n, s in sizes.items()]
    factors = []
    for a, b in itertools.combinations(sizes, 2):
        table = rng.normal(size=(sizes[a], sizes[b]))
        table[rng.random(size=table.shape) < zeros] = -np.inf
        factors.append(TabularFactor(f"f{a}{b}", [a, b], table))
    return FactorGraph(variables, factors)


# v is eliminated first over the clique (a, b, c, v) = 2 × 100 × 150 × 20 = 600,000
# entries: a row of c and v (3,000) fits a block but one of b, c and v (300,000) does not,
# so the blocks run over each value of a (outer) and chunks of b (87 + 13 rows)
_OUTER = {"v": 20, "a": 2, "b": 100, "c": 150}


@pytest.mark.parametrize("k", [1, 5])
def test_blocks_with_outer_rows_and_a_short_last_chunk_equal_enumerate(k):
    graph = _dense(_OUTER, seed=11)
    first = kbest_plan_of(graph, k)[1].buckets[0]
    outer, split, chunk = first.blocks
    assert outer == (0,) and split == 1 and 100 % chunk  # a outer, b split unevenly
    assert 2 * 100 * 150 * 20 > BLOCK_ENTRIES
    assert_same_candidates(infer(graph, None, k, "exact"), infer(graph, None, k, "enumerate"))


def test_blocks_with_outer_rows_hard_zeros_and_evidence_equal_enumerate():
    graph = _dense({"v": 20, "a": 2, "d": 3, "b": 100, "c": 150}, seed=12, zeros=0.2)
    seen = {"d": 1}
    assert kbest_plan_of(graph, 4, seen)[1].buckets[0].blocks[0]  # outer rows
    got = infer(graph, None, 4, "exact", evidence=seen)
    assert_same_candidates(got, infer(graph, None, 4, "enumerate", evidence=seen))
    assert len(got) == 4 and np.all(np.isfinite(got.log_potentials))


def test_a_wide_merge_of_two_long_lists_equals_enumerate():
    # two 100-state leaves leave 100-long lists over the hub c; their merge keeps 482
    # candidate pairs per hub state (> 4 × 100, 4,820 entries): searched by argmax rounds
    rng = np.random.default_rng(13)
    variables = [Variable("l1", list(range(100))), Variable("l2", list(range(100)))]
    variables += [Variable("c", list(range(10)))]
    factors = [
        TabularFactor(f"f{leaf}", ["c", leaf], rng.normal(size=(10, 100))) for leaf in ("l1", "l2")
    ]
    graph = FactorGraph(variables, factors)
    last = kbest_plan_of(graph, 100)[1].buckets[-1]
    assert last.merges[-1].pairs is not None and last.merges[-1].width == 482
    got = infer(graph, None, 100, "exact")
    assert_same_candidates(got, infer(graph, None, 100, "enumerate"))
    assert len({tuple(row) for row in got.indices}) == 100  # no assignment twice


@pytest.mark.parametrize("k", [20, 40])
def test_ties_across_wide_rows_keep_the_totals_and_the_documented_order(k):
    # integer scores: hundreds of equal sums per row. The documented contract
    # (docs/pgm.md, Decisions): the totals equal enumerate's, every rank above the k-th
    # total's tie group is the same, and equal totals rank by the smaller index tuple
    rng = np.random.default_rng(14)
    sizes = {"a": 30, "b": 30, "c": 4}
    variables = [Variable(n, list(range(s))) for n, s in sizes.items()]
    factors = [
        TabularFactor(f"f{x}{y}", [x, y], rng.integers(0, 8, size=(sizes[x], sizes[y])) * 0.5)
        for x, y in (("a", "b"), ("b", "c"), ("a", "c"))
    ]
    graph = FactorGraph(variables, factors)
    got, want = infer(graph, None, k, "exact"), infer(graph, None, k, "enumerate")
    assert len(np.unique(want.log_potentials)) == 2  # 13 tied best, then a tie group cut at k
    np.testing.assert_array_equal(got.log_potentials, want.log_potentials)
    above = want.log_potentials > want.log_potentials[-1]
    np.testing.assert_array_equal(got.indices[above], want.indices[above])
    rows = [tuple(r) for r in got.indices]
    for a, b, la, lb in zip(rows, rows[1:], got.log_potentials, got.log_potentials[1:]):
        assert la > lb or a < b
    assert len(set(rows)) == k


def _hub_of_63_binary_leaves(seed, close):
    """Leaves first, the hub last: the hub's bucket combines 63 two-long lists over the
    hub alone (its whole clique, so none is split off), and its codes pack the hub's
    value and 63 slots: 2**64 codes, more than one 64-bit group. Leaf ``close`` has the
    smallest gap between its two values (so the second best flips it)."""
    rng = np.random.default_rng(seed)
    variables = [Variable(f"l{i}", [0, 1]) for i in range(63)] + [Variable("c", [0, 1])]
    tables = rng.normal(size=(63, 2, 2))  # (leaf, c, l)
    tables[:, :, 1] = tables[:, :, 0] + np.sign(rng.normal(size=(63, 2))) * rng.uniform(
        0.1, 1.0, size=(63, 2)
    )
    tables[close, :, 1] = tables[close, :, 0] - 0.01
    factors = [TabularFactor(f"f{i}", ["c", f"l{i}"], tables[i]) for i in range(63)]
    return FactorGraph(variables, factors), tables


# the first code group holds the hub's value and the slots of leaves 0-60 (2**62 codes,
# beyond float64's 2**53 exact integers: leaf 60's slot is its lowest bit), the second
# the slots of leaves 61 and 62
@pytest.mark.parametrize("close", [0, 60, 62])
def test_codes_of_more_than_one_group_trace_back_the_top_two(close):
    graph, tables = _hub_of_63_binary_leaves(15, close)
    last = kbest_plan_of(graph, 2)[1].buckets[-1]
    assert len(last.listed) == 63 and [len(r) for r in last.radices] == [62, 2]
    # given c the leaves are independent: the best takes every leaf's larger entry, the
    # second best flips the leaf with the smallest gap (2**64 joint states: no enumerate)
    candidates = []
    for c in (0, 1):
        best = tables[:, c, :].argmax(axis=1)
        score = tables[:, c, :].max(axis=1).sum()
        candidates.append((score, [*best, c]))
        gaps = np.abs(tables[:, c, 0] - tables[:, c, 1])
        second = best.copy()
        second[gaps.argmin()] ^= 1
        candidates.append((score - gaps.min(), [*second, c]))
    candidates.sort(key=lambda s: -s[0])
    got = infer(graph, None, 2, "exact")
    np.testing.assert_array_equal(got.indices, [candidates[0][1], candidates[1][1]])
    np.testing.assert_allclose(got.log_potentials, [candidates[0][0], candidates[1][0]])


@pytest.mark.parametrize("k", [1, 3])
def test_running_out_of_memory_within_the_budget_is_a_budget_error(k):
    # a complete graph of 15 16-state variables: the first bucket's output alone holds
    # 16**14 float64 (2**59 bytes, beyond any address space), within a budget of 2**62
    # bytes: the allocation fails at once, and is reported as the budget's error
    names = [f"x{i}" for i in range(15)]
    rng = np.random.default_rng(16)
    graph = FactorGraph(
        [Variable(n, list(range(16))) for n in names],
        [
            TabularFactor(f"f{a}{b}", [a, b], rng.normal(size=(16, 16)))
            for a, b in itertools.combinations(names, 2)
        ],
    )
    plan = kbest_plan_of(graph, k)[1]
    with pytest.raises(MemoryBudgetError, match="ran out of memory") as e:
        infer(graph, None, k, "exact", memory_budget=2**62)
    assert str(e.value).startswith("backend 'exact': elimination at induced width 14 ")
    assert (e.value.induced_width, e.value.budget) == (14, 2**62)
    # by hand: the first bucket's output, 16**14 separator states x a k-list, float64
    # scores plus at least one byte of back-pointer per entry
    assert e.value.entries == 16**14 * k
    assert e.value.bytes_needed >= 9 * e.value.entries
    assert (e.value.entries, e.value.bytes_needed) == (plan.largest_table, plan.peak_bytes)


@pytest.mark.parametrize("budget", [0, -5, True, 2.5, "2GB", None])
def test_memory_budget_must_be_a_positive_integer(budget):
    with pytest.raises(SpecError, match=r"memory_budget must be a positive integer, got "):
        Exact(memory_budget=budget)


def test_a_budget_of_one_byte_is_valid_and_refuses_every_search():
    graph = _dense({"a": 2, "b": 3}, seed=17)
    backend = Exact(memory_budget=1)
    with pytest.raises(MemoryBudgetError) as e:
        search(backend, graph, evaluate(graph, None), 1)
    assert str(e.value).startswith("backend 'exact': elimination at induced width 1 would hold")
    assert e.value.budget == 1


def _chain(n, states, seed):
    rng = np.random.default_rng(seed)
    variables = [Variable(f"x{i}", list(range(states))) for i in range(n)]
    factors = [
        TabularFactor(f"p{i}", [f"x{i}", f"x{i + 1}"], rng.normal(size=(states, states)))
        for i in range(n - 1)
    ]
    return FactorGraph(variables, factors)


_PLAN_STATS = ("elimination_order", "induced_width", "largest_table", "peak_bytes")


def test_stats_are_the_plans_and_follow_the_evidence_pattern():
    graph = _chain(5, 3, seed=18)
    names = [v.name for v in graph.variables]
    # the largest array by hand: the 3 x 3 tables (k = 1, or x2 observed: each bucket's
    # clique is one table, its 3-list message 3 x 3); without evidence at k = 3, x1's
    # bucket adds x0's 3-list over x1 to the (x1, x2) table: 9 states x 3 = 27 entries
    by_hand = {(1, None): 9, (3, "x2"): 9, (3, None): 27, (1, "x0,x4"): 9}
    for k, evidence in ((1, None), (3, {"x2": 1}), (3, None), (1, {"x0": 0, "x4": 2})):
        assert (
            infer(graph, None, k, "exact", evidence=evidence).stats["largest_table"]
            == (by_hand[k, ",".join(evidence) if evidence else None])
        )
        tables, plan = kbest_plan_of(graph, k, evidence)
        got = infer(graph, None, k, "exact", evidence=evidence)
        assert_same_candidates(got, infer(graph, None, k, "enumerate", evidence=evidence))
        order = [names[i] for i in graph.elimination_order(tables.observed_set)]
        assert {key: got.stats[key] for key in _PLAN_STATS} == {
            "elimination_order": order,
            "induced_width": 1,  # a chain: no fill-in
            "largest_table": plan.largest_table,
            "peak_bytes": plan.peak_bytes,
        }
        if evidence:
            assert order[: len(evidence)] == sorted(evidence)  # the observed ones first
        # the budget is checked against the peak: admitted at it, refused one byte below
        assert len(infer(graph, None, k, "exact", evidence=evidence, memory_budget=plan.peak_bytes))
        with pytest.raises(MemoryBudgetError):
            infer(graph, None, k, "exact", evidence=evidence, memory_budget=plan.peak_bytes - 1)


@pytest.mark.parametrize("k", [1, 3])
def test_kbest_max_product_returns_no_assignment_when_nothing_is_possible(k):
    graph = _chain(4, 3, seed=19)
    impossible = FactorGraph(
        graph.variables,
        [TabularFactor(f.name, f.scope, np.full((3, 3), -np.inf)) for f in graph.factors],
    )
    tables, plan = kbest_plan_of(impossible, k)
    got = kbest_max_product(tables, plan)
    assert got.shape == (0, 4) and got.dtype == np.intp


@pytest.mark.parametrize("k", [1, 3, 100])
def test_kbest_max_product_returns_at_most_k_distinct_possible_assignments(k):
    # 3 × 3 × 2 = 18 joint states of which 6 are possible
    rng = np.random.default_rng(20)
    table = rng.normal(size=(3, 3))
    table[1:, :] = -np.inf
    graph = FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", [0, 1, 2]), Variable("c", [0, 1])],
        [TabularFactor("ab", ["a", "b"], table), TabularFactor("c", ["c"], rng.normal(size=2))],
    )
    tables, plan = kbest_plan_of(graph, k)
    got = kbest_max_product(tables, plan)
    want = infer(graph, None, k, "enumerate")
    assert got.dtype == np.intp and got.shape == (min(k, 6), 3)
    np.testing.assert_array_equal(got, want.indices)


def test_kbest_max_product_of_a_graph_without_tables_is_its_one_assignment():
    graph = FactorGraph([Variable("a", ["only"])], [])
    for k in (1, 3):
        tables, plan = kbest_plan_of(graph, k)
        np.testing.assert_array_equal(kbest_max_product(tables, plan), [[0]])


@pytest.mark.parametrize("k", [2, 4, 9])
def test_a_component_with_one_state_multiplies_the_others_lists(k):
    # the final product of the independent parts: the pair's k-list times the 1-long
    # list of a one-value variable's component, whose slots stay those of the k-list
    rng = np.random.default_rng(21)
    graph = FactorGraph(
        [Variable("x0", [0, 1, 2]), Variable("x1", [0, 1, 2]), Variable("one", ["only"])],
        [
            TabularFactor("p", ["x0", "x1"], rng.normal(size=(3, 3))),
            TabularFactor("o", ["one"], np.array([-0.5])),
        ],
    )
    last = kbest_plan_of(graph, k)[1].buckets[-1]
    assert last.var < 0 and len(last.listed) == 1 and last.merges[-1].pairs is None
    got = infer(graph, None, k, "exact")
    assert_same_candidates(got, infer(graph, None, k, "enumerate"))
    assert len(got) == k


def test_slots_carried_from_a_merge_over_part_of_the_clique_equal_enumerate():
    # v's bucket (clique a, b, v): the lists of x1 and x2 over (a, v) are merged first
    # (90,000 × 4 pair entries, too wide to be split off as a product), so their slots,
    # laid out over (a, v) only, are carried into the merge with z's list over (a, b, v)
    rng = np.random.default_rng(22)
    sizes = {"z": 2, "x1": 2, "x2": 2, "v": 300, "a": 300, "b": 2}  # z before v
    scopes = [("a", "v"), ("b", "v"), ("a", "b"), ("x1", "a"), ("x1", "v"), ("x2", "a")]
    scopes += [("x2", "v"), ("z", "a"), ("z", "b"), ("z", "v")]
    graph = FactorGraph(
        [Variable(n, list(range(s))) for n, s in sizes.items()],
        [
            TabularFactor("".join(s), list(s), rng.normal(size=(sizes[s[0]], sizes[s[1]])))
            for s in scopes
        ],
    )
    tables, plan = kbest_plan_of(graph, 5)
    bucket = next(b for b in plan.buckets if b.var == 3)  # v
    assert bucket.clique == (4, 5, 3) and len(bucket.listed) == 3
    wide = [m for m in bucket.merges if m.pairs is not None and m.union == {3, 4}]
    assert wide and 300 * 300 * wide[0].width > BLOCK_ENTRIES
    assert_same_candidates(infer(graph, None, 5, "exact"), infer(graph, None, 5, "enumerate"))
