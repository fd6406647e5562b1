"""pgmpy ↔ pgm: round trips that give back the same numbers, and clear refusals."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from pgm import FactorGraph, SpecError, TabularFactor, Variable, score
from pgm.formats import load_network

pytest.importorskip("pgmpy")

from pgm.interop import from_pgmpy, to_pgmpy  # noqa: E402

# pgmpy's classes are imported in the tests: its modules pull in scikit-learn, pandas and
# scipy.stats (2-3 s of CPU), which every xdist worker would pay at collection, also the
# one that runs none of these tests (docs/testing.md, third pass)


@pytest.mark.parametrize("name", ["asia", "alarm"])
def test_bayesian_network_pgmpy_to_pgm_to_pgmpy_is_equal(name):
    from pgmpy.readwrite import BIFReader

    model = BIFReader(str(resources.files("pgm").joinpath("data", f"{name}.bif"))).get_model()
    graph = from_pgmpy(model)
    assert graph.variable_names == tuple(model.nodes())
    back = to_pgmpy(graph)
    assert type(back) is type(model)
    assert set(back.edges()) == set(model.edges())
    for cpd in model.get_cpds():
        other = back.get_cpds(cpd.variable)
        assert other.variables == cpd.variables
        assert other.state_names == cpd.state_names
        np.testing.assert_array_equal(other.values, cpd.values)  # bitwise
    back.check_model()
    # and our reading of the same file is the same graph
    ours = load_network(name)
    for a, b in zip(ours.factors, graph.factors):
        assert (a.name, a.scope) == (b.name, b.scope)
        np.testing.assert_array_equal(a.log_potential, b.log_potential)


def test_markov_network_round_trip_keeps_zeros_and_state_names():
    from pgmpy.factors.discrete import DiscreteFactor
    from pgmpy.models import DiscreteMarkovNetwork

    model = DiscreteMarkovNetwork([("a", "b"), ("b", "c")])
    fab = DiscreteFactor(
        ["a", "b"],
        [2, 3],
        [[1.0, 0.0, 2.5], [0.5, 3.0, 1.0]],
        state_names={"a": ["lo", "hi"], "b": [10, 20, 30]},
    )
    fbc = DiscreteFactor(
        ["b", "c"],
        [3, 2],
        [[0.2, 0.8], [0.7, 0.3], [1.0, 1.0]],
        state_names={"b": [10, 20, 30], "c": ["x", "y"]},
    )
    model.add_factors(fab, fbc)
    graph = from_pgmpy(model)
    assert graph.variable("b").values == (10, 20, 30)
    assert graph.factor("f0").log_potential[0, 1] == -np.inf
    assert score(graph, {"a": "hi", "b": 20, "c": "x"}) == pytest.approx(np.log(3.0 * 0.7))
    back = to_pgmpy(graph)
    assert type(back) is DiscreteMarkovNetwork
    for mine, theirs in zip(model.get_factors(), back.get_factors()):
        assert theirs.variables == mine.variables
        assert theirs.state_names == mine.state_names
        np.testing.assert_array_equal(theirs.values, mine.values)


def test_refusals_are_clear():
    from pgmpy.models import DiscreteMarkovNetwork

    with pytest.raises(SpecError, match="expected a discrete pgmpy Bayesian or Markov network"):
        from_pgmpy(object())
    loose = FactorGraph(
        [Variable("a", [0, 1])], [TabularFactor("t", ["a"], [0.0, 0.0])]
    )  # sums to 2: not a CPT
    with pytest.raises(SpecError, match="not a conditional table of 'a'"):
        to_pgmpy(loose, kind="bayesian")
    assert type(to_pgmpy(loose)) is DiscreteMarkovNetwork  # auto falls back
    with pytest.raises(SpecError, match="kind must be one of"):
        to_pgmpy(loose, kind="dbn")
