"""Helpers the pgm tests import by name (a uniquely named module: ``from conftest import``
resolves to whichever conftest.py was imported last when tests/cli runs in the same
session)."""

from __future__ import annotations

import numpy as np

from pgm import FactorGraph, NeuralFactor, TabularFactor, Variable, evaluate

__all__ = [
    "KINDS",
    "MAX_JOINT",
    "assert_same_candidates",
    "brute_force_joint",
    "kbest_plan_of",
    "random_context",
    "random_evidence",
    "random_graph",
]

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


def brute_force_joint(tables) -> np.ndarray:
    """The whole joint log-potential (shape ``tables.sizes``) by broadcasting: the oracle.

    Independent of every backend: each table is laid out over all variables with plain
    reshapes and summed.
    """
    n = len(tables.sizes)
    joint = np.zeros(tables.sizes)
    for axes, table in zip(tables.axes, tables.tables):
        shape = [tables.sizes[i] if i in axes else 1 for i in range(n)]
        joint = joint + np.asarray(table).reshape(shape)
    return joint


def random_evidence(graph: FactorGraph, seed: int, count: int) -> dict:
    """``count`` distinct variables of ``graph`` observed at seeded random values."""
    rng = np.random.default_rng(20_000 + seed)
    chosen = rng.choice(len(graph.variables), size=count, replace=False)
    return {
        graph.variables[i].name: graph.variables[i].values[
            int(rng.integers(graph.variables[i].size))
        ]
        for i in sorted(int(c) for c in chosen)
    }


def kbest_plan_of(graph: FactorGraph, k: int, evidence=None):
    """``(tables, plan)``: the graph's tables at no context with ``evidence`` observed, and
    the k-best plan ``exact`` makes for them along the graph's elimination order."""
    from pgm.infer.kbest_plan import plan_kbest

    tables = evaluate(graph, None).observe(graph.evidence_indices(evidence))
    order = graph.elimination_order(tables.observed_set)
    return tables, plan_kbest(tables.sizes, tables.axes, order, k)


def assert_same_candidates(got, want) -> None:
    """The same assignments in the same order, log-potentials within 1e-9."""
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-9, rtol=0)
