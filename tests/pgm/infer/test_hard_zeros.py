"""Hard zeros (-inf log-potentials): never a zero-probability answer when a positive one exists."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint

from pgm import (
    BACKENDS,
    FactorGraph,
    ImpossibleEvidenceError,
    LogTables,
    TabularFactor,
    Variable,
    evaluate,
    log_partition,
    make_backend,
    search,
)
from pgm.infer.marginals import marginals_of_tables


def _with_zeros(graph, context, seed, fraction):
    """The graph's tables at ``context`` with a seeded ``fraction`` of entries set to -inf."""
    rng = np.random.default_rng(seed)
    tables = evaluate(graph, context)
    zeroed = []
    for t in tables.tables:
        t = np.array(t, dtype=np.float64)
        t[rng.random(t.shape) < fraction] = -np.inf
        zeroed.append(t)
    return LogTables(tables.sizes, tables.axes, tuple(zeroed))


@pytest.mark.graphs(2)
@pytest.mark.parametrize("backend", sorted(BACKENDS))
# max-product loopy BP need not converge on a loopy graph (it says so, with this warning);
# what this test checks is its answer, which is never a zero-probability assignment
@pytest.mark.filterwarnings("ignore::pgm.infer.loopy_bp.BPConvergenceWarning")
def test_no_backend_returns_a_zero_probability_assignment(graph_case, backend):
    graph, context, seed = graph_case
    tables = _with_zeros(graph, context, seed, 0.4)
    joint = brute_force_joint(tables)
    options = {"width": 2} if backend == "beam" else {}  # narrow: its prefixes die often
    if backend in ("sample", "pyro"):
        options = {"num_samples": 64, "seed": seed}
    be = make_backend(backend, **options)
    if not np.isfinite(joint.max()):
        with pytest.raises(ImpossibleEvidenceError, match="no assignment of positive probability"):
            search(be, graph, tables, 3)
        return
    got = search(be, graph, tables, 3)
    assert len(got) >= 1 and np.all(np.isfinite(got.log_potentials))
    for row, lp in zip(got.indices, got.log_potentials):
        assert joint[tuple(row)] == pytest.approx(lp, abs=1e-9)
    if backend in ("enumerate", "exact"):
        assert got.log_potentials[0] == pytest.approx(joint.max(), abs=1e-9)


def _zero_graph():
    # p(a) with a hard zero on a=2; b must differ from a where both exist
    table = np.where(np.eye(3, dtype=bool), -np.inf, 0.0)
    return FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", [0, 1, 2])],
        [TabularFactor("ab", ["a", "b"], np.zeros((3, 3)))],
    ), table


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_impossible_evidence_is_said_clearly(backend):
    graph, table = _zero_graph()
    base = evaluate(graph, None)
    tables = LogTables(base.sizes, base.axes, (table,))
    be = make_backend(backend)
    ok = search(be, graph, tables, 1, evidence={"a": 1})
    assert ok.assignments[0]["b"] != 1
    # a table of only zeros in the row a = 1 once b is observed too
    with pytest.raises(
        ImpossibleEvidenceError, match=r"the evidence \{'a': 1, 'b': 1\} has probability zero"
    ):
        search(be, graph, tables, 1, evidence={"a": 1, "b": 1})


def test_marginals_and_log_z_with_hard_zeros():
    graph, table = _zero_graph()
    base = evaluate(graph, None)
    tables = LogTables(base.sizes, base.axes, (table,))
    m = marginals_of_tables(graph, tables.observe({0: 2}))
    np.testing.assert_allclose(m["b"], [0.5, 0.5, 0.0])
    assert m.log_partition == pytest.approx(np.log(2))
    with pytest.raises(ImpossibleEvidenceError, match="probability zero"):
        marginals_of_tables(graph, tables.observe({0: 2, 1: 2}))


def test_log_partition_of_a_flat_table_counts_the_states():
    # a plain TabularFactor holds finite values; log Z of a real graph is finite
    graph, _ = _zero_graph()
    assert log_partition(graph, None, {"a": 0}) == pytest.approx(np.log(3))


def test_zero_weight_particles_are_exact_not_floored():
    from pgm import Context, NeuralFactor

    graph = FactorGraph(
        [Variable("x", [0, 1])], [NeuralFactor("n", ["x"], context=["E"])], contexts=["E"]
    )
    mixed = evaluate(graph, Context.particles({"E": [0.0, 5.0]}, weights=[1.0, 0.0]))
    point = evaluate(graph, {"E": 0.0})
    np.testing.assert_allclose(mixed.tables[0], point.tables[0], atol=1e-12)


@pytest.fixture(scope="module")
def asia():
    from pgm.formats import load_network

    return load_network("asia")  # "either" = tub OR lung, a deterministic CPD


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_deterministic_cpds_are_respected_by_every_backend(asia, backend):
    from pgm import infer, score

    got = infer(asia, None, 3, backend, evidence={"either": "yes", "xray": "no"})
    assert len(got) >= 1
    for a in got.assignments:
        assert a["tub"] == "yes" or a["lung"] == "yes"
        assert np.isfinite(score(asia, a, evidence={"either": "yes", "xray": "no"}))


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_impossible_evidence_on_a_real_network(asia, backend):
    from pgm import infer, marginals

    impossible = {"tub": "yes", "either": "no"}
    with pytest.raises(ImpossibleEvidenceError, match="has probability zero"):
        infer(asia, None, 1, backend, evidence=impossible)
    with pytest.raises(ImpossibleEvidenceError):
        marginals(asia, None, impossible)
    assert log_partition(asia, None, impossible) == -np.inf
