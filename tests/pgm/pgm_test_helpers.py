"""Helpers the pgm tests import by name (a uniquely named module: ``from conftest import``
resolves to whichever conftest.py was imported last when tests/cli runs in the same
session)."""

from __future__ import annotations

import numpy as np

from pgm import FactorGraph

__all__ = ["brute_force_joint", "random_evidence"]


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
