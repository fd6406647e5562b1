"""Batched marginals: the same answers as one call per evidence set, in one pass."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_context, random_evidence, random_graph

from pgm import ImpossibleEvidenceError, SpecError, evaluate, marginals
from pgm.formats import load_network
from pgm.infer.batched import batched_marginals, batched_tables, evidence_matrix
from pgm.tables import logsumexp


def _assert_same(batch, graph, context, evidences, atol=1e-10):
    assert len(batch) == len(evidences)
    for b, ev in enumerate(evidences):
        want = marginals(graph, context, evidence=ev)
        got = batch[b]
        assert set(got.probs) == set(want.probs)
        assert got.log_partition == pytest.approx(want.log_partition, abs=atol)
        for name in want.probs:
            np.testing.assert_allclose(got.probs[name], want.probs[name], atol=atol)


@pytest.mark.parametrize("kind", ["chain", "tree", "loopy"])
def test_random_graphs_match_single_calls(kind):
    for seed in range(3):
        graph, context = random_graph(seed, kind), random_context(seed)
        evidences = [random_evidence(graph, seed + i, i % 3) for i in range(6)]
        _assert_same(batched_marginals(graph, evidences, context), graph, context, evidences)


def test_alarm_matches_single_calls_and_observed_rows_are_point_masses():
    alarm = load_network("alarm")
    evidences = [random_evidence(alarm, s, 1 + s % 6) for s in range(25)]
    evidences = [e for e in evidences if np.isfinite(marginals(alarm, evidence=e).log_partition)]
    batch = batched_marginals(alarm, evidences)
    _assert_same(batch, alarm, None, evidences)
    name, value = next(iter(evidences[0].items()))
    row = batch.probs[name][0]
    assert row[alarm.variable(name).index(value)] == pytest.approx(1.0) and row.sum() == 1.0
    assert batch.stats["batch"] == len(evidences) and batch.stats["chunks"] == 1


def test_a_small_budget_chunks_the_batch_with_the_same_answers():
    graph, context = random_graph(5, "loopy"), random_context(5)
    evidences = [random_evidence(graph, i, 1) for i in range(10)]
    whole = batched_marginals(graph, evidences, context)
    states = whole.stats["clique_states"]
    chunked = batched_marginals(graph, evidences, context, memory_budget=3 * 8 * states * 3)
    assert chunked.stats["chunks"] == 4
    for name in whole.probs:
        np.testing.assert_array_equal(chunked.probs[name], whole.probs[name])


def test_factor_marginals_match_brute_force():
    graph, context = random_graph(7, "loopy"), random_context(7)
    tables = evaluate(graph, context)
    evidences = [{}, random_evidence(graph, 3, 2)]
    obs = evidence_matrix(graph, evidences)
    result = batched_tables(tables, graph.elimination_order(), obs, factor_marginals=True)
    for b, ev in enumerate(evidences):
        cond = tables.observe(graph.evidence_indices(ev))
        joint = brute_force_joint(cond)
        joint = joint - logsumexp(joint, axis=tuple(range(joint.ndim)))
        for f, axes in enumerate(tables.axes):
            drop = tuple(a for a in range(joint.ndim) if a not in axes)
            want = np.exp(logsumexp(joint, axis=drop)) if drop else np.exp(joint)
            # observed variables are sliced in the brute force: compare at their values
            seen = graph.evidence_indices(ev)
            idx = tuple(slice(seen[a], seen[a] + 1) if a in seen else slice(None) for a in axes)
            got = np.exp(result.log_factor_marginals[f][b])
            np.testing.assert_allclose(got[idx], want, atol=1e-12)


def test_impossible_rows_are_named_or_kept_as_nan():
    asia = load_network("asia")
    evidences = [{"xray": "yes"}, {"tub": "yes", "either": "no"}, {}]
    with pytest.raises(ImpossibleEvidenceError, match=r"rows \[1\] \(1 of 3\)"):
        batched_marginals(asia, evidences)
    batch = batched_marginals(asia, evidences, impossible="nan")
    assert batch.log_partition[1] == -np.inf and np.isnan(batch.probs["lung"][1]).all()
    assert np.isfinite(batch.log_partition[[0, 2]]).all()
    assert batch.log_partition[2] == pytest.approx(0.0, abs=1e-12)


def test_bad_evidence_names_the_row():
    asia = load_network("asia")
    with pytest.raises(SpecError, match=r"evidences\[1\]: evidence: 'maybe' is not a value"):
        batched_marginals(asia, [{"xray": "yes"}, {"xray": "maybe"}])
    with pytest.raises(SpecError, match="evidences must be a list of mappings"):
        batched_marginals(asia, {"xray": "yes"})
    with pytest.raises(SpecError, match="impossible must be one of"):
        batched_marginals(asia, [], impossible="skip")
    assert len(batched_marginals(asia, [])) == 0


def test_the_log_space_pass_gives_the_same_answers():
    graph, context = random_graph(8, "loopy"), random_context(8)
    tables = evaluate(graph, context)
    obs = evidence_matrix(graph, [random_evidence(graph, i, 1 + i % 2) for i in range(5)])
    order = graph.elimination_order()
    prob = batched_tables(tables, order, obs, factor_marginals=True)
    log = batched_tables(tables, order, obs, factor_marginals=True, space="log")
    np.testing.assert_allclose(prob.log_z, log.log_z, atol=1e-10)
    for a, b in zip(prob.log_marginals, log.log_marginals):
        np.testing.assert_allclose(np.exp(a), np.exp(b), atol=1e-12)
    for a, b in zip(prob.log_factor_marginals, log.log_factor_marginals):
        np.testing.assert_allclose(np.exp(a), np.exp(b), atol=1e-12)
    with pytest.raises(SpecError, match="space must be one of"):
        batched_tables(tables, order, obs, space="linear")
