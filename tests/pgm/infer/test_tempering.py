"""The compiled annealing / parallel tempering kernel against brute force and itself."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_context, random_graph

from pgm import FactorGraph, SpecError, TabularFactor, Variable, evaluate
from pgm.infer.anneal import spread
from pgm.infer.mplp import floored
from pgm.infer.tempering import flatten, tempering
from pgm.tables import LogTables

SEEDS = list(range(2, 45, 6))  # loopy graphs (factors of one to three variables)


def _spin_glass(side: int, seed: int) -> LogTables:
    rng = np.random.default_rng(seed)
    cells = [Variable(f"c{i}_{j}", [0, 1, 2]) for i in range(side) for j in range(side)]
    pairs = [(f"c{i}_{j}", f"c{i}_{j + 1}") for i in range(side) for j in range(side - 1)]
    pairs += [(f"c{i}_{j}", f"c{i + 1}_{j}") for i in range(side - 1) for j in range(side)]
    factors = [
        TabularFactor(f"e{k}", list(p), rng.normal(0, 2.0, (3, 3))) for k, p in enumerate(pairs)
    ]
    return evaluate(FactorGraph(cells, factors), None)


def test_flat_layout_reproduces_every_local_slice():
    tables = evaluate(random_graph(8, "loopy"), random_context(8))
    flat = flatten(tables)
    rng = np.random.default_rng(0)
    x = (rng.random(len(tables.sizes)) * np.array(tables.sizes)).astype(np.intp)
    for v in range(len(tables.sizes)):
        # the local log-potential of v from the flat rows, against the tables themselves
        got = np.zeros(tables.sizes[v])
        for i in range(flat.vptr[v], flat.vptr[v + 1]):
            base = flat.itoff[i] + sum(
                x[flat.ovar[k]] * flat.ostride[k] for k in range(flat.optr[i], flat.optr[i + 1])
            )
            got += flat.tab[base + np.arange(tables.sizes[v]) * flat.istride[i]]
        want = np.zeros(tables.sizes[v])
        for a, t in zip(tables.axes, tables.tables):
            if v in a:
                want += np.asarray(t)[tuple(slice(None) if u == v else x[u] for u in a)]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("exchange", [False, True])
def test_finds_the_brute_force_optimum(seed, exchange):
    tables = evaluate(random_graph(seed, "loopy"), random_context(seed))
    best = float(brute_force_joint(tables).max())
    got = tempering(tables, sweeps=300, replicas=4, exchange=exchange, seed=seed,
                    scale=spread(tables))  # fmt: skip
    assert got.log_value == pytest.approx(best, abs=1e-9)
    assert got.log_value == float(tables.score(got.assignment[None])[0])
    assert got.sweeps == 300 and len(got.values) == 4


def test_the_answer_is_the_best_visited_state_polished():
    tables = _spin_glass(10, 1)
    got = tempering(tables, sweeps=50, replicas=3, exchange=False, seed=3, scale=spread(tables))
    # the kept state is at least every chain's final one, and T = 0 sweeps leave it a
    # local optimum: no single variable can raise the total
    assert got.log_value >= max(got.values) - 1e-9
    x = got.assignment
    for v in range(len(tables.sizes)):
        for a in range(tables.sizes[v]):
            y = x.copy()
            y[v] = a
            assert float(tables.score(y[None])[0]) <= got.log_value + 1e-9


def test_exchanges_happen_and_are_reported():
    tables = _spin_glass(8, 2)
    got = tempering(tables, sweeps=200, replicas=6, t_min=0.1, t_max=2.0, seed=0,
                    scale=spread(tables))  # fmt: skip
    assert len(got.accepted) == 5 and all(0.0 <= a <= 1.0 for a in got.accepted)
    assert max(got.accepted) > 0.0  # neighbouring temperatures close enough to swap
    assert got.temperatures[0] < got.temperatures[-1]


def test_the_same_seed_gives_the_same_answer():
    tables = _spin_glass(8, 4)
    for exchange in (False, True):
        a = tempering(tables, sweeps=100, seed=11, exchange=exchange)
        b = tempering(tables, sweeps=100, seed=11, exchange=exchange)
        assert a.assignment.tolist() == b.assignment.tolist() and a.values == b.values


def test_a_start_state_is_used_and_time_limit_stops():
    tables = _spin_glass(8, 5)
    start = tempering(tables, sweeps=300, seed=1, scale=spread(tables)).assignment
    cold = tempering(tables, sweeps=2, replicas=2, t_min=1e-3, t_max=1e-3, start=start)
    assert cold.log_value >= float(tables.score(start[None])[0]) - 1e-9  # cold: kept
    timed = tempering(tables, sweeps=10**8, time_limit=0.3, exchange=False)
    assert 1 <= timed.sweeps < 10**8


def test_hard_zeros_need_flooring_and_bad_options_are_refused():
    graph = FactorGraph(
        [Variable("a", [0, 1]), Variable("b", [0, 1])],
        [TabularFactor("f", ["a", "b"], np.array([[0.0, -np.inf], [-np.inf, 1.0]]))],
    )
    tables = evaluate(graph, None)
    with pytest.raises(SpecError, match="tables must be finite"):
        tempering(tables)
    got = tempering(floored(tables), sweeps=20)
    assert got.assignment.tolist() == [1, 1]
    for options, message in [
        ({"sweeps": -1}, "sweeps must be an integer >= 0"),
        ({"replicas": 0}, "replicas must be an integer >= 1"),
        ({"t_min": 0}, "t_min must be a positive number"),
        ({"t_min": 2.0, "t_max": 1.0}, "t_min .* must not exceed t_max"),
    ]:
        with pytest.raises(SpecError, match=message):
            tempering(floored(tables), **options)
