"""Seeded random factor graphs for the pgm tests: chains, trees and loopy graphs."""

from __future__ import annotations

import numpy as np
import pytest

from pgm import FactorGraph, NeuralFactor, TabularFactor, Variable

KINDS = ("chain", "tree", "loopy")
MAX_JOINT = 20_000


def random_graph(seed: int, kind: str) -> FactorGraph:
    """A random graph of ``kind`` with 3-7 variables, domains 2-6, tabular and neural factors.

    The joint stays below ``MAX_JOINT`` states so that ``enumerate`` is quick.
    """
    rng = np.random.default_rng(seed)
    while True:
        n = int(rng.integers(3, 8))
        sizes = [int(s) for s in rng.integers(2, 7, size=n)]
        if int(np.prod(sizes)) <= MAX_JOINT:
            break
    variables = [Variable(f"x{i}", list(range(10, 10 + s))) for i, s in enumerate(sizes)]
    scopes: list[list[int]] = []
    if kind == "chain":
        scopes = [[i, i - 1] for i in range(1, n)]
    elif kind == "tree":
        scopes = [[i, int(rng.integers(0, i))] for i in range(1, n)]
    else:
        scopes = [[i, int(rng.integers(0, i))] for i in range(1, n)]
        for _ in range(int(rng.integers(1, 4))):
            a, b = (int(v) for v in rng.choice(n, size=2, replace=False))
            scopes.append([a, b])
        if n >= 3:
            scopes.append([int(v) for v in rng.choice(n, size=3, replace=False)])
    for i in range(n):
        if rng.random() < 0.6:
            scopes.append([i])
    factors = []
    for j, scope in enumerate(scopes):
        names = [f"x{i}" for i in scope]
        if rng.random() < 0.35:
            context = [c for c in ("E", "B") if rng.random() < 0.7]
            hidden = [] if rng.random() < 0.5 else [int(rng.integers(2, 6))]
            factors.append(
                NeuralFactor(f"f{j}", names, context=context, hidden=hidden, seed=seed * 100 + j)
            )
        else:
            table = rng.normal(scale=1.5, size=[sizes[i] for i in scope])
            factors.append(TabularFactor(f"f{j}", names, table))
    return FactorGraph(variables, factors, contexts=["E", "B"])


def random_context(seed: int) -> dict[str, float]:
    rng = np.random.default_rng(10_000 + seed)
    return {"E": float(rng.uniform(0.0, 0.1)), "B": float(rng.uniform(-1.0, 1.0))}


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
