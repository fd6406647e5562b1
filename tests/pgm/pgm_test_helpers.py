"""Helpers the pgm tests import by name (a uniquely named module: ``from conftest import``
resolves to whichever conftest.py was imported last when tests/cli runs in the same
session)."""

from __future__ import annotations

import numpy as np

from pgm import FactorGraph, evaluate

__all__ = ["assert_same_candidates", "brute_force_joint", "kbest_plan_of", "random_evidence"]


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
