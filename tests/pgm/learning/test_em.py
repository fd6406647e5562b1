"""fit_em: hidden variables and missing values, equal to pgmpy's EM from the same start."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from pgm import FactorGraph, SpecError, TabularFactor, Variable, evaluate
from pgm.formats import load_network
from pgm.learning import fit_em, fit_mle, kl_divergence, sample_data
from pgm.learning.em import _start
from pgm.learning.mle import rebuild


def test_hidden_variable_matches_pgmpy_expectation_maximization():
    pd = pytest.importorskip("pandas")
    estimators = pytest.importorskip("pgmpy.estimators")
    from pgmpy.factors.discrete import TabularCPD

    from pgm.interop import to_pgmpy

    asia = load_network("asia")
    names = list(asia.variable_names)
    data = sample_data(asia, 400, seed=1)
    hidden = np.array(data, dtype=float)
    hidden[:, names.index("either")] = np.nan
    ours = fit_em(asia, hidden, max_iter=3, tol=1e-300, seed=3)
    assert ours.iterations == 3 and not ours.converged
    start = rebuild(asia, _start(asia, evaluate(asia, None), "bayesian", "random", 3))
    states = {v.name: list(range(v.size)) for v in asia.variables}
    init = {}
    for c in to_pgmpy(start).get_cpds():
        init[c.variable] = TabularCPD(
            c.variable,
            c.variable_card,
            c.get_values(),
            evidence=c.variables[1:] or None,
            evidence_card=list(c.cardinality[1:]) or None,
            state_names={v: states[v] for v in c.variables},
        )
    model = to_pgmpy(asia)
    structure = type(model)(model.edges())
    structure.add_nodes_from(model.nodes())
    structure.latents = {"either"}
    frame = pd.DataFrame(data, columns=names).drop(columns=["either"])
    with warnings.catch_warnings():  # pgmpy 1.1 deprecates the class (FutureWarning)
        warnings.simplefilter("ignore", FutureWarning)
        em = estimators.ExpectationMaximization(
            structure, frame, state_names={k: v for k, v in states.items() if k != "either"}
        )
        cpds = em.get_parameters(
            latent_card={"either": 2}, max_iter=3, atol=0.0, init_cpds=init, show_progress=False
        )
    theirs = {c.variable: c for c in cpds}
    for f in ours.graph.factors:
        c = theirs[f.scope[0]]
        values = np.asarray(c.get_values()).reshape(c.cardinality)
        values = np.transpose(values, [list(c.variables).index(v) for v in f.scope])
        np.testing.assert_allclose(np.exp(f.log_potential), values, atol=1e-10, rtol=0)


def test_missing_values_the_likelihood_rises_and_the_fit_is_close():
    asia = load_network("asia")
    data = sample_data(asia, 5000, seed=2).astype(float)
    rng = np.random.default_rng(0)
    data[rng.random(data.shape) < 0.2] = np.nan  # 20 % missing at random
    fit = fit_em(asia, data, pseudo_count=1.0, max_iter=200, tol=1e-8)
    assert fit.converged and fit.iterations > 2
    assert np.all(np.diff(fit.history) >= -1e-9)  # EM never lowers the likelihood
    assert fit.log_likelihood >= fit.history[-1] - 1e-9
    assert kl_divergence(asia, fit.graph) < 0.01


def test_complete_data_takes_one_step_to_the_mle():
    alarm = load_network("alarm")
    data = sample_data(alarm, 2000, seed=5)
    em = fit_em(alarm, data, pseudo_count=1.0, max_iter=2, tol=1e-300, init="uniform")
    mle = fit_mle(alarm, data, pseudo_count=1.0)
    for a, b in zip(em.graph.factors, mle.graph.factors):
        np.testing.assert_allclose(a.log_potential, b.log_potential, atol=1e-10)


def test_a_markov_graph_with_a_hidden_variable_climbs():
    rng = np.random.default_rng(1)
    vs = [Variable(f"x{i}", [0, 1, 2]) for i in range(4)]
    fs = [
        TabularFactor(f"f{i}", [f"x{i}", f"x{i + 1}"], rng.normal(0, 1.5, (3, 3))) for i in range(3)
    ] + [TabularFactor("f3", ["x0", "x3"], rng.normal(0, 1.5, (3, 3)))]
    truth = FactorGraph(vs, fs)
    data = sample_data(truth, 3000, seed=0)
    seen = {f"x{i}": data[:, i] for i in (0, 2, 3)}  # x1 hidden: left out of the mapping
    fit = fit_em(truth, seen, max_iter=15, tol=1e-9, ipf_sweeps=3)
    assert fit.kind == "markov"
    assert np.all(np.diff(fit.history) >= -1e-7) and fit.history[-1] > fit.history[0]


def test_bad_init_and_impossible_rows_are_named():
    asia = load_network("asia")
    with pytest.raises(SpecError, match="init must be one of"):
        fit_em(asia, sample_data(asia, 10), init="kmeans")
    names = asia.variable_names
    row = np.full((1, 8), -1)
    row[0, names.index("tub")] = asia.variable("tub").index("yes")
    row[0, names.index("either")] = asia.variable("either").index("no")
    with pytest.raises(SpecError, match="has probability zero under the current tables"):
        fit_em(asia, row, init="graph")
