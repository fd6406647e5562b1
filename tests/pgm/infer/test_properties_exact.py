"""Exact top-k on random small graphs: sorted, and the enumeration's best k (issue 22)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from pgm_strategies import small_graphs
from pgm_test_helpers import brute_force_joint

from pgm import evaluate, infer


@given(small_graphs(), st.integers(1, 12))
def test_exact_top_k_is_sorted_and_equals_enumeration(graph, k):
    got = infer(graph, None, k, "exact")
    # brute force by hand: every joint state's total, sorted best first
    joint = brute_force_joint(evaluate(graph, None)).reshape(-1)
    best = np.sort(joint)[::-1][: min(k, joint.size)]
    assert len(got) == min(k, graph.joint_size)
    assert np.all(np.diff(got.log_potentials) <= 0)  # best first
    np.testing.assert_allclose(got.log_potentials, best, atol=1e-12, rtol=0)
    # each candidate's total is its own (ties may order differently than a sort would)
    flat = np.ravel_multi_index(tuple(np.asarray(got.indices).T), graph.sizes)
    np.testing.assert_allclose(joint[flat], got.log_potentials, atol=1e-12, rtol=0)
    assert len(set(flat.tolist())) == len(flat)  # distinct assignments
    want = infer(graph, None, k, "enumerate")
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-12, rtol=0)
