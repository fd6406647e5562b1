from __future__ import annotations

import itertools

import numpy as np
import pytest

from pgm import FactorGraph, SpecError, TabularFactor, Variable, infer, score


@pytest.mark.graphs(5)
def test_enumerate_ranks_every_state_by_its_score(graph_case):
    graph, context, seed = graph_case
    got = infer(graph, context, graph.joint_size, "enumerate")
    assert len(got) == graph.joint_size
    assert np.all(np.diff(got.log_potentials) <= 0)
    for row, lp in list(zip(got.indices, got.log_potentials))[:: max(1, graph.joint_size // 7)]:
        assert score(graph, graph.assignment_of(row), context) == pytest.approx(lp, abs=1e-5)
    assert sorted(map(tuple, got.indices)) == list(itertools.product(*map(range, graph.sizes)))


def test_enumerate_refuses_a_joint_above_its_limit():
    variables = [Variable(f"v{i}", list(range(10))) for i in range(4)]
    graph = FactorGraph(variables, [TabularFactor("u", ["v0"], np.zeros(10))])
    with pytest.raises(SpecError, match=r"10000 states, above its limit of 999"):
        infer(graph, None, 1, "enumerate", limit=999)
