"""Seeded random factor graphs for the pgm tests: chains, trees and loopy graphs."""

from __future__ import annotations

import pytest
from pgm_test_helpers import KINDS, random_context, random_graph

NUM_GRAPHS = 60


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "graphs(step): run on every step-th of the 60 random graphs (step coprime to 3)"
    )


def pytest_generate_tests(metafunc):
    if "graph_case" in metafunc.fixturenames:
        marker = metafunc.definition.get_closest_marker("graphs")
        step = marker.args[0] if marker else 1
        seeds = list(range(0, NUM_GRAPHS, step))
        metafunc.parametrize(
            "graph_case", seeds, ids=[f"{KINDS[s % 3]}-seed{s}" for s in seeds], indirect=True
        )


@pytest.fixture
def graph_case(request):
    """(graph, context, seed) for a random graph; kinds cycle chain, tree, loopy."""
    seed = request.param
    return random_graph(seed, KINDS[seed % 3]), random_context(seed), seed
