"""Weighted mini-bucket: upper bounds on log Z and the MAP value, exact at full i-bound."""

from __future__ import annotations

import pytest
from pgm_test_helpers import brute_force_joint, random_context, random_graph

from pgm import SpecError, evaluate
from pgm.infer.budget import elimination_cost
from pgm.infer.mini_bucket import mini_bucket
from pgm.tables import logsumexp

SEEDS = list(range(2, 45, 3))  # loopy graphs


def _case(seed):
    graph = random_graph(seed, "loopy")
    tables = evaluate(graph, random_context(seed))
    joint = brute_force_joint(tables)
    order = graph.elimination_order()
    return tables, order, float(logsumexp(joint, axis=tuple(range(joint.ndim)))), joint


@pytest.mark.parametrize("seed", SEEDS)
def test_bounds_hold_and_are_exact_at_the_induced_width(seed):
    tables, order, log_z, joint = _case(seed)
    width = elimination_cost(tables, order).induced_width
    for ibound in range(1, width + 1):
        s = mini_bucket(tables, order, kind="sum", ibound=ibound)
        m = mini_bucket(tables, order, kind="max", ibound=ibound)
        assert s.upper >= log_z - 1e-9
        assert m.upper >= joint.max() - 1e-9 >= m.lower - 1e-9
        assert m.lower == pytest.approx(float(joint[tuple(m.assignment)]), abs=1e-9)
        if ibound == width:
            assert s.exact and m.exact and s.splits == 0
            assert s.upper == pytest.approx(log_z, abs=1e-9)
            assert m.upper == pytest.approx(float(joint.max()), abs=1e-9)
            assert m.lower == pytest.approx(float(joint.max()), abs=1e-9)


def test_a_smaller_ibound_splits_buckets_and_loosens_the_bound():
    loose = []
    for seed in SEEDS:
        tables, order, log_z, _ = _case(seed)
        s = mini_bucket(tables, order, kind="sum", ibound=1)
        if s.splits:
            assert not s.exact
            loose.append(s.upper - log_z)
    assert loose and min(loose) > 1e-6  # a split bound is strictly loose here


def test_the_entries_limit_alone_is_exact_when_the_cliques_fit():
    tables, order, log_z, _ = _case(5)
    largest = elimination_cost(tables, order).largest_table
    s = mini_bucket(tables, order, max_entries=largest)
    assert s.exact and s.upper == pytest.approx(log_z, abs=1e-9)
    tight = mini_bucket(tables, order, max_entries=max(1, largest // 4))
    assert not tight.exact and tight.upper > log_z + 1e-9


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"kind": "min"}, "kind must be one of"),
        ({"ibound": 0}, "ibound must be a positive integer or None"),
        ({"max_entries": 0}, "max_entries must be a positive integer"),
    ],
)
def test_bad_options_are_named(options, match):
    tables, order, _, _ = _case(2)
    with pytest.raises(SpecError, match=match):
        mini_bucket(tables, order, **options)
