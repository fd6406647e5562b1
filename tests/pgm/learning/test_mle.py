"""fit_mle: counts with a Dirichlet prior for BNs (equal to pgmpy's), IPF for Markov graphs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from pgm import FactorGraph, NeuralFactor, SpecError, TabularFactor, Variable, evaluate
from pgm.formats import load_network
from pgm.infer.batched import batched_tables
from pgm.learning import fit_mle, kl_divergence, log_likelihood, sample_data
from pgm.learning.mle import counts


def _tiny_bn() -> FactorGraph:
    return FactorGraph(
        [Variable("a", ["x", "y"]), Variable("b", [0, 1, 2])],
        [
            TabularFactor("P(a)", ["a"], np.log([0.5, 0.5])),
            TabularFactor("P(b | a)", ["b", "a"], np.log(np.full((3, 2), 1 / 3))),
        ],
    )


def test_hand_counted_tables_with_and_without_a_prior():
    bn = _tiny_bn()
    data = np.array([[0, 0], [0, 0], [0, 2], [0, 1]])  # a is always "x"
    plain = fit_mle(bn, data).graph
    np.testing.assert_allclose(np.exp(plain.factor("P(a)").log_potential), [1.0, 0.0])
    got = np.exp(plain.factor("P(b | a)").log_potential)
    np.testing.assert_allclose(got[:, 0], [0.5, 0.25, 0.25])
    np.testing.assert_allclose(got[:, 1], [1 / 3] * 3)  # unseen parent value: uniform
    laplace = np.exp(fit_mle(bn, data, pseudo_count=1.0).graph.factor("P(b | a)").log_potential)
    np.testing.assert_allclose(laplace[:, 0], [3 / 7, 2 / 7, 2 / 7])
    np.testing.assert_allclose(laplace[:, 1], [1 / 3] * 3)
    by_name = fit_mle(bn, {"a": data[:, 0], "b": data[:, 1]}).graph
    np.testing.assert_array_equal(
        by_name.factor("P(b | a)").log_potential, plain.factor("P(b | a)").log_potential
    )


def test_alarm_matches_pgmpy_maximum_likelihood():
    pd = pytest.importorskip("pandas")
    estimators = pytest.importorskip("pgmpy.estimators")
    from pgm.interop import to_pgmpy

    alarm = load_network("alarm")
    data = sample_data(alarm, 3000, seed=2)
    model = to_pgmpy(alarm)
    structure = type(model)(model.edges())
    structure.add_nodes_from(model.nodes())
    states = {v.name: list(range(v.size)) for v in alarm.variables}
    frame = pd.DataFrame(data, columns=list(alarm.variable_names))
    with warnings.catch_warnings():  # pgmpy 1.1 deprecates the class (FutureWarning)
        warnings.simplefilter("ignore", FutureWarning)
        cpds = estimators.MaximumLikelihoodEstimator(structure, frame, state_names=states)
        theirs = {c.variable: c for c in cpds.get_parameters(n_jobs=1)}
    ours = fit_mle(alarm, data).graph
    for f in ours.factors:
        c = theirs[f.scope[0]]
        values = np.asarray(c.get_values()).reshape(c.cardinality)
        values = np.transpose(values, [list(c.variables).index(v) for v in f.scope])
        np.testing.assert_allclose(np.exp(f.log_potential), values, atol=1e-12, rtol=0)


def test_kl_to_the_truth_falls_like_parameters_over_2n():
    alarm = load_network("alarm")
    free = sum(
        f.log_potential.size - f.log_potential.size // f.log_potential.shape[0]
        for f in alarm.factors
    )  # 509 free parameters
    kls = {}
    for n in (2_000, 20_000):
        fit = fit_mle(alarm, sample_data(alarm, n, seed=n), pseudo_count=1.0)
        kls[n] = kl_divergence(alarm, fit.graph)
    assert kls[20_000] < kls[2_000] / 4
    # the asymptotic expectation E[KL] ≈ free / (2n) (the prior adds a little at small n)
    for n, kl in kls.items():
        assert 0.5 < kl * 2 * n / free < 3.0, (n, kl, free / (2 * n))
    assert kl_divergence(alarm, alarm) == 0.0


def _tree_mrf(seed: int) -> FactorGraph:
    rng = np.random.default_rng(seed)
    vs = [Variable(f"x{i}", list(range(s))) for i, s in enumerate([2, 3, 2, 3])]
    pairs = [(0, 1), (1, 2), (2, 3), (0, 2)]  # one loop
    fs = [
        TabularFactor(f"f{a}{b}", [f"x{a}", f"x{b}"], rng.normal(0, 1, (vs[a].size, vs[b].size)))
        for a, b in pairs
    ]
    return FactorGraph(vs, fs)


def test_markov_graphs_match_the_data_marginals_by_ipf():
    truth = _tree_mrf(0)
    data = sample_data(truth, 4000, seed=1)
    fit = fit_mle(truth, data, tol=1e-9)
    assert fit.kind == "markov" and fit.converged and fit.iterations > 1
    tables = evaluate(fit.graph, None)
    none = np.full((1, 4), -1)
    model = batched_tables(tables, fit.graph.elimination_order(), none, factor_marginals=True)
    for f, axes in enumerate(tables.axes):
        want = counts(data, axes, truth.sizes) / data.shape[0]
        np.testing.assert_allclose(np.exp(model.log_factor_marginals[f][0]), want, atol=1e-8)
    # the maximum likelihood: no worse on the data than the truth itself
    assert log_likelihood(fit.graph, data) >= log_likelihood(truth, data)
    assert fit.log_likelihood == pytest.approx(log_likelihood(fit.graph, data) / 4000)
    assert kl_divergence(truth, fit.graph) < 0.01


def test_bad_data_and_graphs_are_named():
    bn = _tiny_bn()
    with pytest.raises(SpecError, match="column 'b' has missing values; use pgm.learning.fit_em"):
        fit_mle(bn, np.array([[0, np.nan], [1, 2]]))
    with pytest.raises(SpecError, match=r"column 'b', row 1: value index 3 is outside 0..2"):
        fit_mle(bn, np.array([[0, 1], [1, 3]]))
    with pytest.raises(SpecError, match=r"expected an array of shape \(N, 2\)"):
        fit_mle(bn, np.zeros((3, 3), dtype=int))
    with pytest.raises(SpecError, match="pseudo_count must be a finite number"):
        fit_mle(bn, np.zeros((3, 2), dtype=int), pseudo_count=-1)
    with pytest.raises(SpecError, match="kind must be one of"):
        fit_mle(bn, np.zeros((3, 2), dtype=int), kind="tree")
    neural = FactorGraph([Variable("a", [0, 1])], [NeuralFactor("n", ["a"], context=["c"])], ["c"])
    with pytest.raises(SpecError, match="factor 'n' is not a table"):
        fit_mle(neural, np.zeros((3, 1), dtype=int))
