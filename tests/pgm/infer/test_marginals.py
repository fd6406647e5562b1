"""Marginals and log Z: sum-product elimination against brute force and against pgmpy."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_evidence

from pgm import (
    FactorGraph,
    LogTables,
    MemoryBudgetError,
    SpecError,
    TabularFactor,
    Variable,
    evaluate,
    log_partition,
    marginals,
)
from pgm.infer.marginals import marginals_of_tables
from pgm.tables import logsumexp


def _brute_force(graph, context, evidence):
    """(log Z, {name: marginal}) from the whole joint with the evidence sliced in."""
    joint = brute_force_joint(evaluate(graph, context))
    index = tuple(
        graph.variables[i].index(evidence[v.name]) if v.name in evidence else slice(None)
        for i, v in enumerate(graph.variables)
    )
    cond = joint[index]
    free = [v.name for v in graph.variables if v.name not in evidence]
    log_z = float(logsumexp(cond, axis=tuple(range(cond.ndim)))) if cond.ndim else float(cond)
    out = {}
    for j, name in enumerate(free):
        others = tuple(a for a in range(cond.ndim) if a != j)
        out[name] = np.exp(logsumexp(cond, axis=others) - log_z) if others else np.exp(cond - log_z)
    return log_z, out


@pytest.mark.parametrize("observed", [0, 2], ids=["no-evidence", "evidence"])
def test_marginals_and_log_z_equal_brute_force(graph_case, observed):
    graph, context, seed = graph_case
    evidence = random_evidence(graph, seed, observed)
    want_z, want = _brute_force(graph, context, evidence)
    got = marginals(graph, context, evidence)
    assert got.log_partition == pytest.approx(want_z, abs=1e-9)
    assert log_partition(graph, context, evidence) == pytest.approx(want_z, abs=1e-9)
    assert set(got.probs) == set(want)
    for name, p in want.items():
        np.testing.assert_allclose(got[name], p, atol=1e-12)


@pytest.mark.graphs(7)
def test_sample_estimates_are_seeded_and_close(graph_case):
    graph, context, seed = graph_case
    evidence = random_evidence(graph, seed, 1)
    want_z, want = _brute_force(graph, context, evidence)
    a = marginals(graph, context, evidence, method="sample", num_samples=20_000, seed=3)
    b = marginals(graph, context, evidence, method="sample", num_samples=20_000, seed=3)
    assert a.method == "sample" and a.log_partition == b.log_partition
    for name, p in want.items():
        np.testing.assert_array_equal(a[name], b[name])
        # 20,000 draws: the standard error of a frequency is ≤ 0.0036
        np.testing.assert_allclose(a[name], p, atol=0.02)
    assert a.log_partition == pytest.approx(want_z, abs=0.1)


def test_marginals_refuse_beyond_the_budget_with_both_numbers():
    # a 6x6 grid of binary variables: min-fill width 6, largest table 2**7 entries
    n = 6
    variables = [Variable(f"v{r}_{c}", [0, 1]) for r in range(n) for c in range(n)]
    factors = []
    for r in range(n):
        for c in range(n):
            if c + 1 < n:
                factors.append(TabularFactor(f"h{r}{c}", [f"v{r}_{c}", f"v{r}_{c + 1}"], np.eye(2)))
            if r + 1 < n:
                factors.append(TabularFactor(f"w{r}{c}", [f"v{r}_{c}", f"v{r + 1}_{c}"], np.eye(2)))
    graph = FactorGraph(variables, factors)
    ok = marginals(graph)
    width = ok.stats["induced_width"]
    assert width >= n - 1
    with pytest.raises(
        MemoryBudgetError, match=rf"induced width {width} .* entries .* budget"
    ) as e:
        marginals(graph, memory_budget=8 * 2**width - 1)
    assert e.value.induced_width == width and e.value.entries >= 2**width
    assert "beam" in str(e.value)


def test_bad_method_is_rejected():
    graph = FactorGraph([Variable("a", [0, 1])], [])
    with pytest.raises(
        SpecError, match="unknown marginals method 'bp'; known methods: exact, contract, sample"
    ):
        marginals(graph, method="bp")


# -- an independent computation on standard networks (pgmpy's variable elimination) ----


def _from_pgmpy(model):
    """Our graph and its log tables (hard zeros kept as -inf) from a pgmpy BayesianNetwork."""
    names = sorted(model.nodes())
    states = {n: list(model.get_cpds(n).state_names[n]) for n in names}
    variables = [Variable(n, [str(s) for s in states[n]]) for n in names]
    factors, logs = [], []
    for n in names:
        cpd = model.get_cpds(n)
        scope = list(cpd.variables)
        values = cpd.values  # (child, *parents) in cpd.variables order, states as named
        factors.append(TabularFactor(f"p_{n}", scope, np.zeros(values.shape)))
        with np.errstate(divide="ignore"):
            logs.append(np.log(values))
    graph = FactorGraph(variables, factors)
    base = evaluate(graph, None)
    tables = []
    for f, log in zip(graph.factors, logs):
        axes = graph.scope_axes(f)
        order = sorted(range(len(axes)), key=axes.__getitem__)
        tables.append(np.transpose(log, order))
    return graph, LogTables(base.sizes, base.axes, tuple(tables))


@pytest.fixture(scope="module", params=["asia", "alarm"])
def network(request):
    pytest.importorskip("pgmpy")
    from pgmpy.utils import get_example_model

    with warnings.catch_warnings():  # pgmpy's own deprecation notices on import and load
        warnings.simplefilter("ignore")
        from pgmpy.inference import VariableElimination

        model = get_example_model(request.param)
        ve = VariableElimination(model)
    return request.param, ve, *_from_pgmpy(model)


def test_marginals_equal_pgmpy_on_standard_networks(network):
    name, ve, graph, tables = network
    rng = np.random.default_rng(0)
    # the files' CPD columns sum to 1 up to their rounding: log Z without evidence is ~0,
    # and log P(e) = log Z(e) - log Z(no evidence)
    log_z0 = marginals_of_tables(graph, tables).log_partition
    assert log_z0 == pytest.approx(0.0, abs=1e-7)
    for trial in range(3):
        observed = rng.choice(len(graph.variables), size=trial * 2, replace=False)
        evidence = {graph.variables[i].name: graph.variables[i].values[0] for i in sorted(observed)}
        ev_idx = graph.evidence_indices(evidence)
        got = marginals_of_tables(graph, tables.observe(ev_idx))
        queries = [v for v in graph.variable_names if v not in evidence][:8]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for q in queries:
                ref = ve.query([q], evidence=evidence, show_progress=False)
                want = [ref.values[ref.state_names[q].index(s)] for s in graph.variable(q).values]
                np.testing.assert_allclose(got[q], want, atol=1e-9, err_msg=f"{name} {q}")
            if evidence:
                p_e = ve.query(list(evidence), show_progress=False)
                at = tuple(p_e.state_names[v].index(evidence[v]) for v in p_e.variables)
                want_log_p = np.log(p_e.values[at])
                # pgmpy prunes barren nodes, assuming their columns sum to 1 exactly
                assert got.log_partition - log_z0 == pytest.approx(want_log_p, abs=1e-7)
