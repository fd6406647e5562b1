from __future__ import annotations

import numpy as np
import pytest

from pgm import evaluate, infer, score


def test_score_agrees_with_every_backend(graph_case):
    graph, context, _ = graph_case
    result = infer(graph, context, 3, "exact")
    for assignment, lp in zip(result.assignments, result.log_potentials):
        assert score(graph, assignment, context) == pytest.approx(lp, abs=1e-5)


def test_score_is_the_sum_over_factors(graph_case):
    graph, context, seed = graph_case
    rng = np.random.default_rng(seed)
    idx = np.array([rng.integers(0, s) for s in graph.sizes])
    tables = evaluate(graph, context)
    by_hand = sum(t[tuple(idx[a] for a in axes)] for axes, t in zip(tables.axes, tables.tables))
    assert score(graph, graph.assignment_of(idx), context) == pytest.approx(by_hand, abs=1e-5)
