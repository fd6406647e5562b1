"""Loopy BP against brute force: exact on chains and trees, a report on loopy graphs."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_context, random_evidence, random_graph

from pgm import ImpossibleEvidenceError, SpecError, evaluate, infer, solve
from pgm.formats import load_network
from pgm.infer.loopy_bp import BPConvergenceWarning, LoopyBP, bp_marginals, loopy_bp
from pgm.tables import logsumexp

TREES = [(kind, seed) for kind in ("chain", "tree") for seed in range(6)]


def _brute(graph, context, evidence=None):
    tables = evaluate(graph, context).observe(graph.evidence_indices(evidence))
    joint = brute_force_joint(tables)
    log_z = float(logsumexp(joint, axis=tuple(range(joint.ndim))))
    return tables, joint, log_z


@pytest.mark.parametrize(("kind", "seed"), TREES)
def test_sum_product_is_exact_on_trees(kind, seed):
    graph, context = random_graph(seed, kind), random_context(seed)
    evidence = random_evidence(graph, seed, 1) if seed % 2 else None
    tables, joint, log_z = _brute(graph, context, evidence)
    got = bp_marginals(graph, context, evidence)
    assert got.method == "bp" and got.stats["converged"] and got.stats["iterations"] > 1
    assert got.log_partition == pytest.approx(log_z, abs=1e-7)
    for name, p in got.probs.items():
        v = graph.variable_index(name)
        axes = tuple(a for a in range(joint.ndim) if a != v)
        want = np.exp(logsumexp(joint, axis=axes) - log_z)
        np.testing.assert_allclose(p, want, atol=1e-7)
    assert set(got.probs) == set(graph.variable_names) - set(evidence or {})


@pytest.mark.parametrize(("kind", "seed"), TREES)
def test_max_product_decodes_the_map_on_trees(kind, seed):
    graph, context = random_graph(seed, kind), random_context(seed)
    tables, joint, _ = _brute(graph, context)
    result = loopy_bp(tables, kind="max", icm_sweeps=0)  # the decoding alone
    assert result.converged
    want = np.unravel_index(int(np.argmax(joint)), joint.shape)
    assert tuple(int(i) for i in result.assignment) == tuple(int(i) for i in want)
    assert result.log_partition == pytest.approx(float(joint.max()), abs=1e-9)
    got = infer(graph, context, backend="bp")
    assert got.log_potentials[0] == pytest.approx(float(joint.max()), abs=1e-9)
    assert got.stats["converged"] is True


def test_loopy_graphs_get_an_answer_and_a_report():
    errors = []
    for seed in range(2, 30, 3):
        graph, context = random_graph(seed, "loopy"), random_context(seed)
        _, joint, log_z = _brute(graph, context)
        got = bp_marginals(graph, context)
        for p in got.probs.values():
            assert p.sum() == pytest.approx(1.0) and (p >= 0).all()
        v = graph.variable_index(next(iter(got.probs)))
        axes = tuple(a for a in range(joint.ndim) if a != v)
        want = np.exp(logsumexp(joint, axis=axes) - log_z)
        errors.append(float(np.abs(got.probs[graph.variable_names[v]] - want).max()))
        assert np.isfinite(got.log_partition)
    # an approximation: not exact on loops, but not far off on these small graphs
    assert max(errors) > 1e-6 and float(np.mean(errors)) < 0.1


def test_not_converging_is_never_silent():
    graph, context = random_graph(2, "loopy"), random_context(2)
    with pytest.warns(BPConvergenceWarning, match="did not converge in 2 iterations"):
        got = bp_marginals(graph, context, max_iter=2)
    assert got.stats["converged"] is False and got.stats["residual"] > 0
    with pytest.warns(BPConvergenceWarning):
        found = infer(graph, context, backend="bp", max_iter=1)
    assert found.stats["converged"] is False and found.stats["iterations"] == 1


def test_hard_zeros_and_evidence_on_a_tree():
    graph, context = random_graph(4, "tree"), random_context(4)
    tables = evaluate(graph, context)
    zeroed = []
    rng = np.random.default_rng(0)
    for t in tables.tables:
        t = np.array(t)
        t[rng.random(t.shape) < 0.3] = -np.inf
        zeroed.append(t)
    tables = type(tables)(tables.sizes, tables.axes, tuple(zeroed)).observe({0: 0})
    joint = brute_force_joint(tables)
    log_z = float(logsumexp(joint, axis=tuple(range(joint.ndim))))
    if not np.isfinite(log_z):
        pytest.skip("this seed zeroes the whole joint")
    result = loopy_bp(tables, kind="sum")
    assert result.log_partition == pytest.approx(log_z, abs=1e-7)
    p1 = np.exp(logsumexp(joint - log_z, axis=tuple(a for a in range(joint.ndim) if a != 1)))
    np.testing.assert_allclose(np.exp(result.log_beliefs[1, : tables.sizes[1]]), p1, atol=1e-7)


def test_impossible_evidence_is_found_not_hidden_by_the_floor():
    asia = load_network("asia")  # "either" is tub OR lung
    for evidence in ({"tub": "yes", "either": "no"}, {"lung": "yes", "either": "no"}):
        with pytest.raises(ImpossibleEvidenceError):
            bp_marginals(asia, evidence=evidence)
        assert solve(asia, evidence=evidence, query="pr", method="bp").log_partition == -np.inf
    assert np.isfinite(bp_marginals(asia, evidence={"xray": "yes"}).log_partition)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"damping": 1.0}, "damping must be a number in"),
        ({"max_iter": 0}, "max_iter must be a positive integer"),
        ({"tol": -1.0}, "tol must be a positive number"),
    ],
)
def test_bad_options_are_named(options, match):
    with pytest.raises(SpecError, match=match):
        LoopyBP(**options)


def test_the_fixed_point_on_alarm_is_pyagrums_loopy_belief_propagation():
    gum = pytest.importorskip("pyagrum")
    from pathlib import Path

    import pgm

    path = Path(pgm.__file__).parent / "data" / "alarm.bif"
    bn = gum.loadBN(str(path))
    alarm = load_network("alarm")
    evidence = {"HR": "HIGH", "BP": "LOW"}
    engine = gum.LoopyBeliefPropagation(bn)
    engine.setEpsilon(1e-12)
    engine.setMaxIter(10_000)
    engine.setEvidence(evidence)
    engine.makeInference()
    ours = bp_marginals(alarm, evidence=evidence, tol=1e-12, max_iter=5000)
    for name, p in ours.probs.items():
        var = bn.variable(name)
        labels = [var.label(i) for i in range(var.domainSize())]
        theirs = [engine.posterior(name)[{name: label}] for label in labels]
        mine = [p[alarm.variable(name).index(label)] for label in labels]
        np.testing.assert_allclose(mine, theirs, atol=1e-6)
