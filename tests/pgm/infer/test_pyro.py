from __future__ import annotations

import numpy as np
import pytest

from pgm import infer


@pytest.mark.graphs(2)  # pyro is slow; every other graph keeps the suite within budget
def test_pyro_map_equals_exact(graph_case):
    graph, context, seed = graph_case
    want = infer(graph, context, 1, "exact")
    got = infer(graph, context, 1, "pyro")
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-6)


@pytest.mark.graphs(10)
def test_pyro_top_k_starts_with_the_map_and_is_seeded(graph_case):
    graph, context, seed = graph_case
    exact = infer(graph, context, 4, "exact")
    a = infer(graph, context, 4, "pyro", num_samples=64, seed=1)
    b = infer(graph, context, 4, "pyro", num_samples=64, seed=1)
    np.testing.assert_array_equal(a.indices[0], exact.indices[0])
    np.testing.assert_array_equal(a.indices, b.indices)
    assert 1 <= len(a) <= 4


def test_pyro_refuses_graphs_beyond_torch_dims():
    import pytest

    from pgm import FactorGraph, SpecError, TabularFactor, Variable

    variables = [Variable(f"v{i}", [0, 1]) for i in range(61)]
    graph = FactorGraph(variables, [TabularFactor("u", ["v0"], [0.0, 1.0])])
    with pytest.raises(SpecError, match="pyro serves at most 60"):
        infer(graph, None, 1, "pyro")
