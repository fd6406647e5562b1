"""Evidence in every backend: observed variables fixed, the answer covers the others."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_evidence

from pgm import BACKENDS, FactorGraph, SpecError, TabularFactor, Variable, evaluate, infer, score


def _brute_force_top(graph, context, evidence, k):
    """The k best (total, full index tuple) with the evidence, from the whole joint."""
    joint = brute_force_joint(evaluate(graph, context))
    index = [slice(None)] * len(graph.variables)
    for name, value in evidence.items():
        i = graph.variable_index(name)
        index[i] = slice(graph.variables[i].index(value), graph.variables[i].index(value) + 1)
    mask = np.full(joint.shape, -np.inf)
    mask[tuple(index)] = 0.0
    flat = (joint + mask).reshape(-1)
    best = np.argsort(-flat, kind="stable")[:k]
    return flat[best], np.stack(np.unravel_index(best, joint.shape), axis=1)


@pytest.mark.graphs(2)
@pytest.mark.parametrize("backend", ["enumerate", "exact", "beam"])
def test_evidence_answers_equal_brute_force(graph_case, backend):
    graph, context, seed = graph_case
    evidence = random_evidence(graph, seed, 1 + seed % 2)
    options = {"width": graph.joint_size} if backend == "beam" else {}
    got = infer(graph, context, 4, backend, evidence=evidence, **options)
    totals, indices = _brute_force_top(graph, context, evidence, len(got))
    np.testing.assert_allclose(got.log_potentials, totals, atol=1e-9, rtol=0)
    strictly_above = totals > totals[-1]
    np.testing.assert_array_equal(got.indices[strictly_above], indices[strictly_above])
    observed = set(evidence)
    for a in got.assignments:
        assert set(a) == set(graph.variable_names) - observed
    assert got.evidence == evidence


@pytest.mark.graphs(4)
@pytest.mark.parametrize("backend", ["sample", "pyro"])
def test_sampling_backends_find_the_conditional_map(graph_case, backend):
    graph, context, seed = graph_case
    evidence = random_evidence(graph, seed, 1)
    want = infer(graph, context, 1, "exact", evidence=evidence)
    # pyro: candidate 1 is its exact MAP; sample: 4000 exact draws find it
    k, draws = (1, 16) if backend == "pyro" else (2, 4000)
    got = infer(graph, context, k, backend, evidence=evidence, num_samples=draws, seed=0)
    np.testing.assert_array_equal(got.indices[0], want.indices[0])
    for row in got.indices:  # the observed column always holds the evidence
        for name, value in evidence.items():
            i = graph.variable_index(name)
            assert graph.variables[i].values[row[i]] == value


@pytest.mark.graphs(3)
def test_score_with_evidence_equals_the_candidates_totals(graph_case):
    graph, context, seed = graph_case
    evidence = random_evidence(graph, seed, 2)
    got = infer(graph, context, 3, "exact", evidence=evidence)
    for a, lp in zip(got.assignments, got.log_potentials):
        assert score(graph, a, context, evidence=evidence) == pytest.approx(lp, abs=1e-5)


@pytest.fixture
def tiny():
    return FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", ["lo", "hi"])],
        [
            TabularFactor("fa", ["a"], [0.0, 2.0, 1.0]),
            TabularFactor("fab", ["a", "b"], [[0.0, 0.5], [0.0, -3.0], [1.5, 0.0]]),
        ],
    )


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_every_backend_on_hand_checked_evidence(tiny, backend):
    # b = hi: a=0 → 0.5, a=1 → -1.0, a=2 → 1.0
    got = infer(tiny, None, 2, backend, evidence={"b": "hi"})
    assert got.assignments[0] == {"a": 2}
    assert got.log_potentials[0] == pytest.approx(1.0)
    if backend != "pyro":
        assert got.assignments[1] == {"a": 0}


@pytest.mark.parametrize(
    ("evidence", "match"),
    [
        ({"zz": 1}, r"evidence: unknown variable 'zz' \(observed as 1; declared: \['a', 'b'\]\)"),
        (
            {"b": "mid"},
            r"evidence: 'mid' is not a value of variable 'b' \(its values: \['lo', 'hi'\]\)",
        ),
        ({"a": 3}, r"evidence: 3 is not a value of variable 'a'"),
    ],
    ids=["unknown-variable", "unknown-state", "out-of-domain-number"],
)
def test_bad_evidence_names_variable_and_value(tiny, evidence, match):
    for backend in BACKENDS:
        with pytest.raises(SpecError, match=match):
            infer(tiny, None, 1, backend, evidence=evidence)


def test_score_rejects_an_assignment_that_contradicts_the_evidence(tiny):
    with pytest.raises(SpecError, match="'b' is 'lo' in the assignment but observed as 'hi'"):
        score(tiny, {"a": 0, "b": "lo"}, None, evidence={"b": "hi"})


def test_evidence_reuses_the_cached_order_per_pattern(tiny):
    first = tiny.elimination_order(frozenset({1}))
    infer(tiny, None, 1, "exact", evidence={"b": "lo"})
    infer(tiny, None, 1, "exact", evidence={"b": "hi"})
    # one order per evidence pattern (the observed set), not per value or per query
    assert tiny.elimination_order(frozenset({1})) is first
    assert first[0] == 1  # observed variables come first


def test_observing_everything_scores_the_one_assignment(tiny):
    got = infer(tiny, None, 3, "exact", evidence={"a": 1, "b": "lo"})
    assert len(got) == 1 and got.assignments == ({},)
    assert got.log_potentials[0] == pytest.approx(2.0)
