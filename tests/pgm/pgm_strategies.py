"""Hypothesis strategies for the pgm property tests: small graphs of tabular factors.

A uniquely named module (like pgm_test_helpers) so that the tests import it by name.
Graphs hold 1-4 variables of 1-3 values (joints of at most 81 states, so brute force is
instant), 1-5 factors over 1-3 distinct variables each, log-potentials in [-3, 3]
rounded to 1/8 (ties between assignments happen, as they do in real tables).
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from pgm import FactorGraph, TabularFactor, Variable

__all__ = ["evidence_of", "small_graphs"]


@st.composite
def small_graphs(draw, max_variables: int = 4) -> FactorGraph:
    sizes = draw(st.lists(st.integers(1, 3), min_size=1, max_size=max_variables))
    n = len(sizes)
    variables = [Variable(f"v{i}", [f"s{j}" for j in range(s)]) for i, s in enumerate(sizes)]
    factors = []
    for j in range(draw(st.integers(1, 5))):
        scope = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=min(3, n), unique=True))
        shape = [sizes[i] for i in scope]
        count = int(np.prod(shape))
        values = draw(st.lists(st.integers(-24, 24), min_size=count, max_size=count))
        table = np.array(values, dtype=np.float64).reshape(shape) / 8.0
        factors.append(TabularFactor(f"f{j}", [f"v{i}" for i in scope], table))
    return FactorGraph(variables, factors)


@st.composite
def evidence_of(draw, graph: FactorGraph) -> dict:
    """Some variables (not all) observed at drawn values."""
    n = len(graph.variables)
    observed = draw(st.lists(st.integers(0, n - 1), max_size=n - 1, unique=True))
    return {
        graph.variables[i].name: draw(st.sampled_from(list(graph.variables[i].values)))
        for i in sorted(observed)
    }
