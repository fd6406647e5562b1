"""Properties of marginals and log Z on random small graphs (Hypothesis, issue 22)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from pgm_strategies import evidence_of, small_graphs
from pgm_test_helpers import brute_force_joint

from pgm import FactorGraph, TabularFactor, Variable, evaluate, log_partition, marginals


@given(small_graphs())
def test_marginals_sum_to_one_and_equal_brute_force(graph):
    joint = brute_force_joint(evaluate(graph, None))
    top = joint.max()
    log_z = float(top + np.log(np.exp(joint - top).sum()))
    p = np.exp(joint - log_z)
    got = marginals(graph)
    assert abs(got.log_partition - log_z) <= 1e-9 * max(1.0, abs(log_z))
    for i, v in enumerate(graph.variables):
        want = p.sum(axis=tuple(a for a in range(p.ndim) if a != i))
        assert abs(got.probs[v.name].sum() - 1.0) <= 1e-12
        np.testing.assert_allclose(got.probs[v.name], want, atol=1e-12, rtol=0)


def _reduced(graph: FactorGraph, evidence: dict) -> tuple[FactorGraph, float]:
    """The graph with the observed variables removed and every table sliced at their
    values (by hand), and the constant of the tables left with no free variable."""
    keep = [v for v in graph.variables if v.name not in evidence]
    constant = 0.0
    factors = []
    for f in graph.factors:
        index = tuple(
            graph.variable(name).index(evidence[name]) if name in evidence else slice(None)
            for name in f.scope
        )
        table = np.asarray(f.log_potential)[index]
        scope = [name for name in f.scope if name not in evidence]
        if scope:
            factors.append(TabularFactor(f.name, scope, table))
        else:
            constant += float(table)
    return FactorGraph([Variable(v.name, list(v.values)) for v in keep], factors), constant


@given(st.data())
def test_log_z_under_evidence_is_log_z_of_the_reduced_graph(data):
    graph = data.draw(small_graphs())
    evidence = data.draw(evidence_of(graph))
    reduced, constant = _reduced(graph, evidence)
    got = log_partition(graph, evidence=evidence)
    if not reduced.factors:  # every table fully observed: Z = exp(constant) x states left
        want = constant + float(np.log(np.prod(reduced.sizes)))
    else:
        want = log_partition(reduced) + constant
    assert abs(got - want) <= 1e-9 * max(1.0, abs(want))
    m = marginals(graph, evidence=evidence)
    assert sorted(m.probs) == sorted(v.name for v in reduced.variables)
