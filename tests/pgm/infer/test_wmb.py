"""The tightened weighted mini-bucket bound against brute force: always an upper bound on
log Z, exact at the induced width, never looser than the uniform-weight bound."""

from __future__ import annotations

import numpy as np
import pytest
from pgm_test_helpers import brute_force_joint, random_context, random_evidence, random_graph

from pgm import SpecError, evaluate
from pgm.infer.budget import elimination_cost
from pgm.infer.mini_bucket import mini_bucket
from pgm.infer.wmb import sized_entries, total_entries, wmb
from pgm.tables import LogTables, logsumexp

SEEDS = list(range(2, 45, 3))  # loopy graphs


def _case(seed, evidence=False, zeros=0.0):
    graph = random_graph(seed, "loopy")
    tables = evaluate(graph, random_context(seed))
    if zeros:
        rng = np.random.default_rng(seed)
        cut = []
        for t in tables.tables:
            t = np.array(t, dtype=np.float64)
            t[rng.random(t.shape) < zeros] = -np.inf
            cut.append(t)
        tables = LogTables(tables.sizes, tables.axes, tuple(cut))
    if evidence:
        tables = tables.observe(graph.evidence_indices(random_evidence(graph, seed, 1)))
    observed = tables.observed_set
    order = tuple(v for v in graph.elimination_order(observed) if v not in observed)
    joint = brute_force_joint(tables)
    return tables, order, float(logsumexp(joint, axis=tuple(range(joint.ndim))))


@pytest.mark.parametrize("seed", SEEDS)
def test_an_upper_bound_tighter_than_uniform_and_exact_at_the_induced_width(seed):
    tables, order, log_z = _case(seed, evidence=seed % 2 == 1)
    width = elimination_cost(tables, order).induced_width
    for ibound in range(1, width + 1):
        uniform = mini_bucket(tables, order, ibound=ibound).upper
        got = wmb(tables, order, ibound=ibound)
        assert got.initial == pytest.approx(uniform, abs=1e-9)  # the same mini-buckets
        assert log_z - 1e-9 <= got.upper <= uniform + 1e-12
        assert got.upper == min(got.history)
        if ibound == width:
            assert got.exact and got.splits == 0 and got.stopped == "exact"
            assert got.upper == pytest.approx(log_z, abs=1e-9)


def test_the_tightening_closes_most_of_the_gap():
    gaps = []
    for seed in SEEDS:
        tables, order, log_z = _case(seed)
        got = wmb(tables, order, ibound=1)
        uniform = mini_bucket(tables, order, ibound=1).upper
        gaps.append(((got.upper - log_z), (uniform - log_z)))
    tightened, uniform = np.array(gaps).T
    assert np.all(uniform > 1e-3)  # every one is split and loose
    assert tightened.sum() < 0.5 * uniform.sum()  # measured: about a third


@pytest.mark.parametrize("seed", SEEDS[:6])
def test_hard_zeros_keep_the_bound_finite_and_valid(seed):
    tables, order, log_z = _case(seed, zeros=0.3)
    got = wmb(tables, order, ibound=1)
    assert np.isfinite(got.upper) or not np.isfinite(log_z)
    assert got.upper >= log_z - 1e-9
    assert all(np.all(~np.isnan(n.theta)) for n in got.nodes)


def test_the_shifts_keep_the_tables_total():
    tables, order, _ = _case(8)
    got = wmb(tables, order, ibound=1)
    x = np.stack(np.unravel_index(np.arange(tables.joint_size), tables.sizes), axis=1)
    total = (
        sum(n.theta[tuple(x[:, a] for a in n.axes)] for n in got.nodes)
        + got.constant
        - sum(np.log(tables.sizes[v]) for v, ids in zip(order, got.buckets) if not ids)
    )
    np.testing.assert_allclose(total, tables.score(x), atol=1e-9)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"ibound": 0}, "ibound must be a positive integer or None"),
        ({"max_entries": 0}, "max_entries must be a positive integer"),
        ({"max_iter": 0}, "max_iter must be a positive integer"),
    ],
)
def test_bad_options_are_named(options, match):
    tables, order, _ = _case(2)
    with pytest.raises(SpecError, match=match):
        wmb(tables, order, **options)


def test_an_order_missing_a_variable_is_named():
    tables, order, _ = _case(2)
    with pytest.raises(SpecError, match="order must hold every variable"):
        wmb(tables, order[:-1])


def test_the_entries_count_and_the_size_that_fits_a_total():
    tables, order, _ = _case(20)
    for size in (4, 16, 64, 1 << 20):
        got = wmb(tables, order, max_entries=size)
        assert total_entries(tables, order, size) == sum(n.theta.size for n in got.nodes)
    fits = sized_entries(tables, order, budget=total_entries(tables, order, 16), largest=1 << 20,
                         smallest=2)  # fmt: skip
    assert total_entries(tables, order, fits) <= total_entries(tables, order, 16)
    assert fits >= 16 and total_entries(tables, order, 2 * fits) > total_entries(tables, order, 16)


def test_the_beliefs_are_the_bounds_gradient():
    from pgm.infer.wmb import _backward, _beliefs, _received, _with, forward_messages

    tables, order, _ = _case(14)
    got = wmb(tables, order, ibound=1, max_iter=2)
    nodes, buckets = list(got.nodes), got.buckets
    roots = [j for j, n in enumerate(nodes) if not n.sep]

    def bound(ns):
        messages = forward_messages(ns, buckets)
        return sum(float(messages[j]) for j in roots)

    messages = forward_messages(nodes, buckets)
    beta = _backward(nodes, buckets, messages)
    eps = 1e-6
    for j, node in enumerate(nodes):
        belief = np.exp(_beliefs(nodes, j, _received(nodes, j, messages), messages[j], beta))
        assert belief.sum() == pytest.approx(1.0, abs=1e-9)
        for k in range(0, node.theta.size, max(1, node.theta.size // 4)):
            bumped = node.theta.copy().ravel()
            bumped[k] += eps
            changed = list(nodes)
            changed[j] = _with(node, theta=bumped.reshape(node.theta.shape))
            slope = (bound(changed) - bound(nodes)) / eps
            assert slope == pytest.approx(belief.ravel()[k], abs=1e-5)
