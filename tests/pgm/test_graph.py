from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from pgm import FactorGraph, NeuralFactor, SpecError, TabularFactor, Variable


def _vars(*sizes):
    return [Variable(f"v{i}", list(range(s))) for i, s in enumerate(sizes)]


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (
            lambda: FactorGraph(_vars(2, 2), [TabularFactor("f", ["v0", "zz"], np.zeros((2, 2)))]),
            r"factor 'f': unknown variable 'zz' in scope",
        ),
        (
            lambda: FactorGraph([*_vars(2), Variable("v0", [1, 2])], []),
            "duplicate variable name 'v0'",
        ),
        (
            lambda: FactorGraph(
                _vars(2), [TabularFactor("f", ["v0"], [0, 0]), TabularFactor("f", ["v0"], [0, 0])]
            ),
            "duplicate factor name 'f'",
        ),
        (lambda: FactorGraph(_vars(2), [], contexts=["E", "E"]), "duplicate context name 'E'"),
        (lambda: FactorGraph(_vars(2), [], contexts=["v0"]), "both as a variable and as a context"),
        (
            lambda: FactorGraph(
                _vars(2), [NeuralFactor("n", ["v0"], context=["E"])], contexts=["B"]
            ),
            r"factor 'n': context 'E' is not declared",
        ),
        (
            lambda: FactorGraph(_vars(2, 3), [TabularFactor("t", ["v0", "v1"], np.zeros((3, 2)))]),
            r"factor 't': log_potential has shape \[3, 2\]",
        ),
        (lambda: FactorGraph([], []), "at least one variable"),
    ],
    ids=[
        "unknown-variable",
        "duplicate-variable",
        "duplicate-factor",
        "duplicate-context",
        "variable-context-clash",
        "undeclared-context",
        "table-shape",
        "no-variables",
    ],
)
def test_bad_graphs_name_the_offender(build, match):
    with pytest.raises(SpecError, match=match):
        build()


def test_networkx_graph_is_bipartite_variables_factors():
    g = FactorGraph(
        _vars(2, 3, 2),
        [
            TabularFactor("a", ["v0", "v1"], np.zeros((2, 3))),
            TabularFactor("b", ["v1", "v2"], np.zeros((3, 2))),
        ],
    ).to_networkx()
    assert nx.is_bipartite(g)
    assert set(g.neighbors(("factor", "a"))) == {("variable", "v0"), ("variable", "v1")}
    assert g.nodes[("variable", "v1")]["size"] == 3


def test_chain_elimination_order_adds_no_fill_in():
    n = 7
    graph = FactorGraph(
        _vars(*[3] * n),
        [TabularFactor(f"p{i}", [f"v{i}", f"v{i + 1}"], np.zeros((3, 3))) for i in range(n - 1)],
    )
    order = graph.elimination_order()
    assert sorted(order) == list(range(n))
    # min-fill on a chain eliminates from the ends: each eliminated variable is a leaf
    inter = graph.interaction_graph()
    for v in order:
        assert inter.degree(v) <= 1
        inter.remove_node(v)


def test_loopy_order_keeps_the_cycle_small():
    # a 6-cycle needs exactly one fill-in edge per elimination after the first: width 2
    graph = FactorGraph(
        _vars(*[2] * 6),
        [TabularFactor(f"p{i}", [f"v{i}", f"v{(i + 1) % 6}"], np.zeros((2, 2))) for i in range(6)],
    )
    inter = graph.interaction_graph()
    for v in graph.elimination_order():
        assert inter.degree(v) <= 2
        nbrs = list(inter.neighbors(v))
        inter.add_edges_from((a, b) for a in nbrs for b in nbrs if a < b)
        inter.remove_node(v)


def test_expansion_order_follows_the_chain():
    graph = FactorGraph(
        _vars(2, 2, 2, 2),
        [TabularFactor(f"p{i}", [f"v{i}", f"v{i + 1}"], np.zeros((2, 2))) for i in range(3)],
    )
    order = graph.expansion_order()
    inter = graph.interaction_graph()
    for i in range(1, len(order)):
        assert any(inter.has_edge(order[i], u) for u in order[:i])


def test_assignment_round_trip_and_errors():
    graph = FactorGraph([Variable("a", [0.5, 1.5]), Variable("b", ["x", "y"])], [])
    assert graph.assignment_of(graph.indices_of({"a": 1.5, "b": "x"})) == {"a": 1.5, "b": "x"}
    with pytest.raises(SpecError, match=r"no value for \['b'\]"):
        graph.indices_of({"a": 1.5})
    with pytest.raises(SpecError, match="unknown variable 'c'"):
        graph.indices_of({"a": 1.5, "b": "x", "c": 1})
