"""Approximate MAP search (MPLP dual, annealing, tree blocks) against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_context, random_evidence, random_graph

from pgm import FactorGraph, SpecError, TabularFactor, Variable, evaluate, infer, solve
from pgm.infer.anneal import anneal
from pgm.infer.map_search import MapSearch, map_search
from pgm.infer.mplp import mplp
from pgm.infer.tree_blocks import tree_block_anneal, tree_block_search

SEEDS = list(range(2, 45, 6))  # loopy graphs


def _case(seed, evidence=None):
    graph = random_graph(seed, "loopy")
    tables = evaluate(graph, random_context(seed)).observe(graph.evidence_indices(evidence))
    return graph, tables, brute_force_joint(tables)


def _grid(side: int, seed: int, hard: bool = False) -> FactorGraph:
    """A frustrated spin glass on a side × side grid of ternary variables (couplings of
    both signs, weak fields); with ``hard``, some pairs forbidden outright."""
    rng = np.random.default_rng(seed)
    cells = [Variable(f"c{i}_{j}", [0, 1, 2]) for i in range(side) for j in range(side)]
    pairs = [(f"c{i}_{j}", f"c{i}_{j + 1}") for i in range(side) for j in range(side - 1)]
    pairs += [(f"c{i}_{j}", f"c{i + 1}_{j}") for i in range(side - 1) for j in range(side)]
    factors = []
    for k, p in enumerate(pairs):
        table = rng.normal(0, 2.0, (3, 3))
        if hard and k % 3 == 0:
            table[rng.integers(3), rng.integers(3)] = -np.inf
        factors.append(TabularFactor(f"e{k}", list(p), table))
    factors += [TabularFactor(f"u{c.name}", [c.name], rng.normal(0, 0.3, 3)) for c in cells]
    return FactorGraph(cells, factors)


@pytest.mark.parametrize("seed", SEEDS)
def test_finds_the_optimum_and_bounds_it(seed):
    evidence = random_evidence(random_graph(seed, "loopy"), seed, 1) if seed % 4 else None
    _, tables, joint = _case(seed, evidence)
    best = float(joint.max())
    got = map_search(tables, sweeps=200, block_moves=20, rounds=30, seed=seed)
    assert got.log_value == pytest.approx(best, abs=1e-9)
    assert got.log_value == float(tables.score(got.assignment[None])[0])  # its tables' value
    assert got.upper >= best - 1e-9 and got.gap >= 0
    assert got.stats["dual"]["iterations"] >= 1 and got.stats["runs"][0]["rounds"] >= 1


@pytest.mark.parametrize("seed", SEEDS)
def test_each_stage_alone(seed):
    _, tables, joint = _case(seed)
    best = float(joint.max())
    dual = mplp(tables, max_iter=100)
    assert dual.upper >= best - 1e-9 >= dual.log_value - 2e-9
    assert dual.log_value == float(tables.score(dual.assignment[None])[0])
    assert all(b <= a + 1e-9 for a, b in zip(dual.history, dual.history[1:]))  # descent
    start = np.zeros(len(tables.sizes), dtype=np.intp)
    moved = tree_block_search(tables, start, rounds=40, seed=seed)
    assert moved.log_value >= float(tables.score(start[None])[0])
    assert all(b >= a for a, b in zip(moved.history, moved.history[1:]))  # never lower
    hot = anneal(tables, sweeps=100, replicas=4, seed=seed)
    assert hot.log_value == max(hot.values) <= best + 1e-9
    assert hot.log_value == float(tables.score(hot.assignment[None])[0])


def test_tree_blocks_are_exact_on_a_tree():
    graph = random_graph(3, "tree")
    tables = evaluate(graph, random_context(3))
    joint = brute_force_joint(tables)
    got = tree_block_search(tables, np.zeros(len(tables.sizes), dtype=np.intp), rounds=1)
    assert got.log_value == pytest.approx(float(joint.max()), abs=1e-9)  # one block: all
    assert got.block_mean == 1.0


def test_dual_is_tight_on_a_tree():
    tables = evaluate(random_graph(5, "tree"), random_context(5))
    dual = mplp(tables, max_iter=200)
    assert dual.upper == pytest.approx(float(brute_force_joint(tables).max()), abs=1e-6)


def test_spin_glass_with_hard_zeros_beats_its_start_and_stays_bounded():
    graph = _grid(6, 1, hard=True)
    tables = evaluate(graph, None)
    got = map_search(tables, sweeps=300, block_moves=30, rounds=40, seed=0)
    assert np.isfinite(got.log_value)  # found a feasible assignment
    assert got.upper >= got.log_value
    assert got.log_value >= got.stats["dual"]["decoded"]
    assert got.log_value == float(tables.score(got.assignment[None])[0])


def test_the_same_seed_gives_the_same_answer():
    tables = evaluate(_grid(6, 2), None)
    a = map_search(tables, sweeps=200, block_moves=20, rounds=20, seed=7)
    b = map_search(tables, sweeps=200, block_moves=20, rounds=20, seed=7)
    assert a.assignment.tolist() == b.assignment.tolist() and a.log_value == b.log_value
    assert a.upper == b.upper
    c = anneal(tables, sweeps=100, seed=1).values
    assert c == anneal(tables, sweeps=100, seed=1).values


def test_time_limit_stops_every_stage():
    tables = evaluate(_grid(8, 3), None)
    got = map_search(tables, max_iter=10**6, sweeps=10**6, rounds=10**6, time_limit=0.5)
    # the caps are out of reach: only the time limit can have stopped the dual and annealing
    assert all(r["stopped"] in ("time", "patience") for r in got.stats["runs"])
    assert got.stats["runs"][0]["anneal_sweeps"] < 10**6 and got.stats["dual"]["iterations"] < 10**6


def test_backend_and_solve_by_name():
    graph = random_graph(8, "loopy")
    context = random_context(8)
    joint = brute_force_joint(evaluate(graph, context))
    got = infer(graph, context, backend="search", sweeps=100, block_moves=10, rounds=20)
    assert got.log_potentials[0] == pytest.approx(float(joint.max()), abs=1e-9)
    assert "gap" in got.stats and got.stats["dual"]["iterations"] >= 1
    answer = solve(graph, context, query="map", method="search")
    assert answer.method == "search" and answer.log_value == pytest.approx(float(joint.max()))
    found = answer.stats["search"]
    assert found["upper_bound"] >= answer.log_value - 1e-9
    assert answer.exact == (found["gap"] <= 1e-9 * max(1, abs(joint.max())))
    assert answer.upper_bound == (None if answer.exact else found["upper_bound"])
    tight = solve(graph, context, query="map", memory_budget=8)  # exact refused: the search
    assert tight.method == "search" and "exact_refused" in tight.stats


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"max_iter": -1}, "max_iter must be a non-negative integer"),
        ({"sweeps": 1.5}, "sweeps must be an integer"),
        ({"replicas": 0}, "replicas must be an integer >= 1"),
        ({"rounds": "many"}, "rounds must be a non-negative integer"),
        ({"patience": 0}, "patience must be a positive integer"),
        ({"seed": -3}, "seed must be a non-negative integer"),
        ({"time_limit": 0}, "time_limit must be a positive number"),
    ],
)
def test_bad_options_are_refused(options, message):
    with pytest.raises(SpecError, match=message):
        MapSearch(**options)
    tables = evaluate(random_graph(2, "loopy"), random_context(2))
    with pytest.raises(SpecError, match=message):
        map_search(tables, **options)


def test_bad_anneal_schedule_and_method_query():
    tables = evaluate(random_graph(2, "loopy"), random_context(2))
    with pytest.raises(SpecError, match="t_end .* must not exceed t_start"):
        anneal(tables, t_start=0.1, t_end=0.5)
    with pytest.raises(SpecError, match="answers query 'map' only"):
        solve(random_graph(2, "loopy"), random_context(2), query="pr", method="search")


@pytest.mark.parametrize("seed", SEEDS[:4])
def test_tree_block_annealing_keeps_the_best_visited(seed):
    _, tables, joint = _case(seed)
    start = np.zeros(len(tables.sizes), dtype=np.intp)
    got = tree_block_anneal(tables, start, rounds=60, t_start=2.0, t_end=0.01, seed=seed)
    assert got.rounds == 60 and got.stopped == "rounds"
    assert got.log_value == float(tables.score(got.assignment[None])[0]) <= joint.max() + 1e-9
    assert got.log_value >= float(tables.score(start[None])[0])
    assert all(b >= a for a, b in zip(got.history, got.history[1:]))  # the best so far
    again = tree_block_anneal(tables, start, rounds=60, t_start=2.0, t_end=0.01, seed=seed)
    assert again.assignment.tolist() == got.assignment.tolist()


def test_tree_block_annealing_samples_a_tree_exactly():
    # on a tree one block holds every variable, so each move is an exact joint draw:
    # at a very low temperature it is the optimum
    tables = evaluate(random_graph(3, "tree"), random_context(3))
    best = float(brute_force_joint(tables).max())
    start = np.zeros(len(tables.sizes), dtype=np.intp)
    cold = tree_block_anneal(tables, start, rounds=1, t_start=1e-6, t_end=1e-6)
    assert cold.log_value == pytest.approx(best, abs=1e-9)
    hot = tree_block_anneal(tables, start, rounds=30, t_start=50.0, t_end=50.0, seed=1)
    assert hot.log_value <= best + 1e-9 and hot.rounds == 30  # hot draws: no move refused


def test_bad_block_options_are_refused():
    tables = evaluate(random_graph(2, "loopy"), random_context(2))
    start = np.zeros(len(tables.sizes), dtype=np.intp)
    with pytest.raises(SpecError, match="t_end must be a positive number"):
        tree_block_anneal(tables, start, t_end=0.0)
    with pytest.raises(SpecError, match="block_moves must be a non-negative integer"):
        map_search(tables, block_moves=-1)
