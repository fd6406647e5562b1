"""sample_data: ancestral for Bayesian networks, exact by elimination otherwise, seeded."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import random_graph

from pgm import SpecError, marginals
from pgm.formats import load_network
from pgm.learning import sample_data
from pgm.learning.sampling import is_bayesian


def _frequencies_match(graph, data, atol):
    m = marginals(graph)
    for j, var in enumerate(graph.variables):
        freq = np.bincount(data[:, j], minlength=var.size) / data.shape[0]
        np.testing.assert_allclose(freq, m[var.name], atol=atol)


def test_a_bayesian_network_is_sampled_ancestrally_and_matches_its_marginals():
    asia = load_network("asia")
    assert is_bayesian(asia)
    data = sample_data(asia, 20_000, seed=1)
    assert data.shape == (20_000, 8) and data.dtype == np.intp
    _frequencies_match(asia, data, 0.015)
    # hard zeros are respected: "either" is tub OR lung
    names = asia.variable_names
    tub, lung, either = (names.index(n) for n in ("tub", "lung", "either"))
    yes = asia.variable("tub").index("yes")
    e_yes = asia.variable("either").index("yes")
    assert (data[data[:, tub] == yes, either] == e_yes).all()
    assert (data[data[:, lung] == yes, either] == e_yes).all()


def test_seeds_reproduce_and_differ():
    asia = load_network("asia")
    a, b = sample_data(asia, 500, seed=3), sample_data(asia, 500, seed=3)
    np.testing.assert_array_equal(a, b)
    assert (sample_data(asia, 500, seed=4) != a).any()
    assert sample_data(asia, 0).shape == (0, 8)


def test_a_markov_graph_is_sampled_exactly_by_elimination():
    graph = random_graph(5, "loopy")
    tables_only = graph  # its neural factors take contexts: give one
    data = sample_data(tables_only, 20_000, seed=0, context={"E": 0.05, "B": 0.2})
    m = marginals(graph, {"E": 0.05, "B": 0.2})
    for j, var in enumerate(graph.variables):
        freq = np.bincount(data[:, j], minlength=var.size) / data.shape[0]
        np.testing.assert_allclose(freq, m[var.name], atol=0.015)


@pytest.mark.parametrize("n", [-1, 2.5, True])
def test_bad_n_is_named(n):
    with pytest.raises(SpecError, match="n must be a non-negative integer"):
        sample_data(load_network("asia"), n)
