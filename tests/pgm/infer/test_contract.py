"""Tensor-network contraction (method="contract", the UAI solver): log Z, marginals and
MAP against brute force on the random graphs, through both numeric forms, with hard zeros,
isolated variables and disconnected parts."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_evidence

from pgm import (
    FactorGraph,
    ImpossibleEvidenceError,
    MemoryBudgetError,
    TabularFactor,
    Variable,
    evaluate,
    log_partition,
    marginals,
)
from pgm.infer.contract import contract_log_z, contract_marginals
from pgm.infer.contract_map import contract_map
from pgm.infer.contraction_plan import (
    _CountedCost,
    _min_fill_pairs,
    _OutOfTime,
    plan_contraction,
    plan_from_ssa,
)
from pgm.infer.uai_task import solve
from pgm.tables import logsumexp


def _oracle(tables):
    joint = brute_force_joint(tables)
    free = [v for v in range(len(tables.sizes)) if v not in tables.observed_set]
    flat = joint.reshape(-1)
    log_z = float(logsumexp(flat, axis=0))
    probs = {}
    for v in free:
        others = tuple(a for a in range(joint.ndim) if a != v)
        probs[v] = np.exp(logsumexp(joint, axis=others) - log_z)
    return log_z, probs, joint


@pytest.mark.graphs(2)
@pytest.mark.parametrize("observed", [0, 2])
def test_contract_marginals_log_z_and_map_equal_brute_force(graph_case, observed):
    graph, context, seed = graph_case
    evidence = random_evidence(graph, seed, observed) if observed else {}
    tables = evaluate(graph, context).observe(graph.evidence_indices(evidence))
    log_z, probs, joint = _oracle(tables)
    got = marginals(graph, context, evidence, method="contract")
    assert got.log_partition == pytest.approx(log_z, abs=1e-9)
    for v, p in probs.items():
        np.testing.assert_allclose(got[graph.variable_names[v]], p, atol=1e-12)
    assert log_partition(graph, context, evidence, method="contract") == pytest.approx(
        log_z, abs=1e-9
    )
    # MAP on the same tree: the joint's maximum, reached by the returned assignment
    leaves = [a for a in tables.axes if a]
    arrays = [t for a, t in zip(tables.axes, tables.tables) if a]
    const = sum(float(t) for a, t in zip(tables.axes, tables.tables) if not a)
    plan = plan_contraction(tables.sizes, leaves)
    best = contract_map(plan, arrays)
    assert best.log_value + const == pytest.approx(float(joint.max()), abs=1e-9)
    full = tables.full_indices(np.array(best.assignment))
    assert float(tables.score(full)[0]) == pytest.approx(float(joint.max()), abs=1e-9)


def _grid(n: int, coupling: float, zeros: bool = False) -> FactorGraph:
    """An n × n binary grid with strong couplings (log-potentials ±coupling)."""
    rng = np.random.default_rng(n)
    variables = [Variable(f"g{i}", [0, 1]) for i in range(n * n)]
    factors = []
    for i in range(n * n):
        r, c = divmod(i, n)
        factors.append(TabularFactor(f"u{i}", [f"g{i}"], rng.normal(scale=coupling, size=2)))
        for j in ([i + 1] if c + 1 < n else []) + ([i + n] if r + 1 < n else []):
            t = rng.normal(scale=coupling, size=(2, 2))
            if zeros and rng.random() < 0.3:
                t[0, 1] = -np.inf
            factors.append(TabularFactor(f"p{i}_{j}", [f"g{i}", f"g{j}"], t))
    return FactorGraph(variables, factors)


@pytest.mark.parametrize(
    ("coupling", "zeros"),
    [(0.5, False), (400.0, False), (60.0, True), (60.0, False)],
    ids=["soft", "huge", "zeros", "wide"],
)
def test_both_numeric_forms_agree_with_variable_elimination(coupling, zeros):
    # huge couplings push tensors beyond float64's range: the log form must take over;
    # wide ones (tables within 650 nats, products beyond 700) take the rescaled product
    graph = _grid(4, coupling, zeros)
    tables = evaluate(graph, None)
    leaves = [a for a in tables.axes if a]
    plan = plan_contraction(tables.sizes, leaves)
    result = contract_marginals(plan, list(tables.tables))
    ref = marginals(graph)  # the library's variable elimination, independent of this code
    assert result.log_z == pytest.approx(ref.log_partition, rel=1e-12, abs=1e-9)
    for v, name in enumerate(graph.variable_names):
        np.testing.assert_allclose(np.exp(result.log_marginals[v]), ref[name], atol=1e-10)
    assert contract_log_z(plan, list(tables.tables)).log_z == pytest.approx(result.log_z, rel=1e-12)
    if coupling > 100:
        assert result.log_steps > 0  # the guard switched to the log form
    else:
        assert result.linear_steps > 0
    if coupling == 60.0 and not zeros:
        assert result.rescaled_steps > 0 and result.log_steps == 0


def test_isolated_and_disconnected_variables_count_in_log_z():
    # x2 is in no table: it multiplies Z by 3 and has a uniform marginal
    graph = FactorGraph(
        [Variable("x0", [0, 1]), Variable("x1", [0, 1]), Variable("x2", [0, 1, 2])],
        [
            TabularFactor("a", ["x0"], np.log([0.2, 0.8])),
            TabularFactor("b", ["x1"], np.log([1.0, 3.0])),
        ],
    )
    m = marginals(graph, method="contract")
    assert m.log_partition == pytest.approx(np.log(1.0 * 4.0 * 3.0))
    np.testing.assert_allclose(m["x2"], [1 / 3] * 3)
    np.testing.assert_allclose(m["x1"], [0.25, 0.75])


def test_impossible_evidence_and_budget_are_reported():
    graph = FactorGraph(
        [Variable("a", [0, 1]), Variable("b", [0, 1])],
        [TabularFactor("f", ["a", "b"], np.array([[0.0, -np.inf], [-np.inf, 0.0]]))],
    )
    with pytest.raises(ImpossibleEvidenceError):
        marginals(graph, evidence={"a": 0, "b": 1}, method="contract")
    assert log_partition(graph, evidence={"a": 0, "b": 1}, method="contract") == -np.inf
    with pytest.raises(ImpossibleEvidenceError):
        solve(graph, {0: 0, 1: 1}, "MAP")
    with pytest.raises(MemoryBudgetError, match="memory budget"):
        marginals(_grid(6, 1.0), method="contract", memory_budget=1000)


def test_plans_are_deterministic_and_choose_the_cheapest():
    graph = _grid(6, 1.0)
    tables = evaluate(graph, None)
    leaves = [a for a in tables.axes if a]
    a = plan_contraction(tables.sizes, leaves, seed=3)
    b = plan_contraction(tables.sizes, leaves, seed=3)
    assert a.steps == b.steps
    # no tree worse than the min-fill one is kept; a 6 x 6 grid contracts at width <= 7
    assert a.width <= 7.0
    assert a.steps[-1].axes == ()


def _grid_scopes(side: int) -> list[tuple[int, ...]]:
    """The pairwise scopes of a side × side grid (variable r * side + c)."""
    out = []
    for r in range(side):
        for c in range(side):
            v = r * side + c
            if c + 1 < side:
                out.append((v, v + 1))
            if r + 1 < side:
                out.append((v, v + side))
    return out


def test_weighted_min_fill_runs_where_domains_differ_and_the_cheaper_tree_is_kept():
    assert "weighted-min-fill" not in plan_contraction([4] * 36, _grid_scopes(6)).searches
    rng = np.random.default_rng(5)
    won = 0
    for _ in range(6):
        sizes = [int(s) for s in rng.choice([2, 2, 2, 16], size=36)]
        scopes = _grid_scopes(6) + [tuple(int(x) for x in rng.choice(36, 2, replace=False))]
        plan = plan_contraction(sizes, scopes, trials=0)
        assert plan.searches[:2] == ("min-fill", "weighted-min-fill")
        trees = {
            weighted: plan_from_ssa(sizes, scopes, _min_fill_pairs(sizes, scopes, weighted), "")
            for weighted in (False, True)
        }
        assert plan.work <= min(t.work for t in trees.values())
        won += trees[True].work < trees[False].work
    assert won  # the weighted order finds the cheaper tree on some of these networks


def test_the_planning_budget_follows_the_problem():
    # an easy network: its min-fill tree contracts in about a millisecond, far less than
    # a greedy search would take, so min-fill is the only search
    easy = plan_contraction([2] * 36, _grid_scopes(6))
    assert easy.searches == ("min-fill",)
    assert easy.optimiser == "min-fill"
    # a harder one (width 20: 4 values a variable): greedy and randomised runs pay for
    # themselves, and the tree kept is no worse than the two deterministic searches'
    sizes, scopes = [4] * 100, _grid_scopes(10)
    hard = plan_contraction(sizes, scopes, seed=1)
    plain = plan_contraction(sizes, scopes, trials=0)
    assert hard.searches[:2] == ("min-fill", "greedy")
    assert hard.searches[2].startswith("random-greedy×")
    assert plain.searches == ("min-fill", "greedy")
    assert hard.work <= plain.work
    assert hard.steps == plan_contraction(sizes, scopes, seed=1).steps  # deterministic
    # a tree beyond max_entries makes every search run, looking for one that fits
    tight = plan_contraction([2] * 36, _grid_scopes(6), max_entries=1, trials=4)
    assert tight.searches == ("min-fill", "greedy", "random-greedy×4")


def test_the_wall_clock_stop_only_drops_later_searches():
    sizes, scopes = [4] * 100, _grid_scopes(10)
    free = plan_contraction(sizes, scopes, seed=1)
    # a stop far away changes nothing: the same searches, the same tree
    late = plan_contraction(sizes, scopes, seed=1, search_seconds=1e9)
    assert late.searches == free.searches and late.steps == free.steps
    # a stop already passed: the min-fill tree, and the answer says the clock stopped it
    now = plan_contraction(sizes, scopes, seed=1, search_seconds=0.0)
    assert now.searches == ("min-fill", "clock-stop")
    assert now.steps == plan_from_ssa(sizes, scopes, _min_fill_pairs(sizes, scopes), "").steps
    # a search running past the stop is abandoned from inside opt_einsum's greedy
    cost = _CountedCost(deadline=0.0)
    with pytest.raises(_OutOfTime):
        for _ in range(1024):
            cost(4, 2, 2, 0, 0, 0)
    assert cost.calls == 1024


@pytest.mark.parametrize(
    "shape",
    [(200, 1, 2, 4), (200, 2, 4, 1), (200, 3, 1, 5), (3, 1, 2, 4), (50, 4, 8, 6), (100, 1, 64, 64)],
)
def test_every_batched_product_kernel_equals_matmul(shape):
    from pgm.infer.contract import _bmm

    n, i, j, k = shape
    rng = np.random.default_rng(sum(shape))
    a = rng.random((n, i, j))
    b = np.ascontiguousarray(rng.random((n, k, j))).transpose(0, 2, 1)  # a strided operand
    np.testing.assert_allclose(_bmm(a, b), np.matmul(a, b), rtol=1e-14, atol=0)
    assert _bmm(a, b).shape == (n, i, k)
