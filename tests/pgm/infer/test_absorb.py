"""Absorbing covered tables before contraction: the decision from the scopes, the merged
log-tables, and log Z / marginals equal to contracting every table separately."""

from __future__ import annotations

import numpy as np

from pgm.infer.absorb import absorb, absorption
from pgm.infer.contract import contract_marginals
from pgm.infer.contraction_plan import plan_contraction
from pgm.tables import logsumexp


def _joint(sizes, leaves, arrays):
    """log of the product of the tables over every variable, by broadcasting."""
    out = np.zeros(sizes)
    for axes, t in zip(leaves, arrays):
        out = out + _broadcast(t, axes, len(sizes))
    return out


def _broadcast(t, axes, n):
    order = sorted(range(len(axes)), key=lambda k: axes[k])
    shape = [1] * n
    for k in order:
        shape[axes[k]] = t.shape[k]
    return np.transpose(t, order).reshape(shape)


def test_absorption_picks_the_first_covering_table_and_keeps_the_rest():
    sizes = [2, 3, 2, 2]
    leaves = [(1,), (0, 1), (1, 0), (2,), (0, 1, 3), (2, 3), (3,)]
    kept, host = absorption(sizes, leaves)
    # (1,) -> the first covering table in (entries, position) order: (0, 1) [6 entries];
    # (0, 1) -> (1, 0) (same entries, later); (1, 0) -> (0, 1, 3); (2,) -> (2, 3);
    # (3,) -> (2, 3) (4 entries before 12)
    assert host == [1, 2, 4, 5, 4, 5, 5]
    assert kept == [4, 5]


def test_absorbed_tables_give_the_same_joint_log_z_and_marginals():
    rng = np.random.default_rng(7)
    sizes = [2, 3, 2, 4]
    leaves = [(1,), (0, 1), (1, 0), (2,), (3, 0, 1), (2, 3), (3,), (2, 3)]
    arrays = [rng.normal(size=[sizes[a] for a in leaf]) for leaf in leaves]
    arrays[3][1] = -np.inf  # a hard zero survives the merge
    before = [a.copy() for a in arrays]
    kept_leaves, merged = absorb(sizes, leaves, arrays)
    assert kept_leaves == [(3, 0, 1), (2, 3)]
    assert all(np.array_equal(a, b) for a, b in zip(arrays, before))  # inputs untouched
    full = _joint(sizes, leaves, arrays)
    np.testing.assert_allclose(_joint(sizes, kept_leaves, merged), full, rtol=0, atol=1e-12)
    assert np.isneginf(merged[1][1]).all()
    log_z = float(logsumexp(full.reshape(-1), axis=0))
    plan = plan_contraction(sizes, kept_leaves)
    result = contract_marginals(plan, merged)
    assert abs(result.log_z - log_z) < 1e-12
    for v in range(len(sizes)):
        others = tuple(a for a in range(len(sizes)) if a != v)
        expected = logsumexp(full, axis=others) - log_z
        np.testing.assert_allclose(np.exp(result.log_marginals[v]), np.exp(expected), atol=1e-12)


def test_nothing_covered_leaves_the_tables_as_they_are():
    sizes = [2, 2, 2]
    leaves = [(0, 1), (1, 2), (0, 2)]
    arrays = [np.zeros((2, 2))] * 3
    kept_leaves, merged = absorb(sizes, leaves, arrays)
    assert kept_leaves == leaves and all(m is a for m, a in zip(merged, arrays))
    assert absorption(sizes, leaves) == ([0, 1, 2], [0, 1, 2])
