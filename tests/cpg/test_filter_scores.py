"""The pure candidate filter (SPEC §4): which candidates survive and how s(P) ranks them.

tests/sim/control/test_candidate_filter.py checks the proposed controller executes its choice.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cpg import CPG, CPGConfig, GaitParams, candidate_scores, convergence_times, horizon_filter


def test_a_finite_t_p_beyond_the_horizon_is_dropped_like_inf():
    t_p = np.array([0.2, 1.0, 1.0 + 1e-9, 1.5, np.inf, np.nan])
    assert horizon_filter(t_p, 1.0).tolist() == [True, True, False, False, False, False]
    scores = candidate_scores(np.ones(6), t_p, horizon_s=1.0)
    assert np.isfinite(scores).tolist() == [True, True, False, False, False, False]
    assert scores[0] > scores[1]  # same p: the faster one scores higher


def test_p_is_normalised_over_every_candidate_not_only_the_survivors():
    probs = np.array([0.6, 0.3, 0.1])
    t_p = np.array([np.inf, 0.5, 0.5])
    scores = candidate_scores(probs, t_p, time_weight=0.0)
    np.testing.assert_allclose(scores[1:], [0.3, 0.1])  # not [0.75, 0.25]
    assert scores[0] == -np.inf


def test_zero_probabilities_are_uniform_and_the_time_term_decides():
    t_p = np.array([0.9, 0.3, 1.2])
    scores = candidate_scores(np.zeros(3), t_p)
    np.testing.assert_allclose(scores, 1.0 / 3.0 + 0.1 * (2.0 - t_p))
    assert int(np.argmax(scores)) == 1


@pytest.mark.parametrize(("prob_weight", "time_weight"), [(2.0, 0.5), (0.0, 1.0), (1.0, 0.0)])
def test_the_weights_enter_linearly(prob_weight, time_weight):
    probs, t_p = np.array([0.5, 0.25, 0.25]), np.array([0.4, 0.1, 1.9])
    scores = candidate_scores(
        probs, t_p, prob_weight=prob_weight, time_weight=time_weight, horizon_s=2.0
    )
    np.testing.assert_allclose(scores, prob_weight * probs + time_weight * (2.0 - t_p))


@pytest.mark.parametrize("formulation", ["proposed", "legacy"])
def test_a_short_horizon_drops_the_candidates_that_need_longer(formulation):
    # from the running tripod, the tripod itself is stable at once; a wave needs to
    # re-phase five legs, which takes longer than 0.3 s in both formulations
    state = CPG(GaitParams.for_gait("tripod")).state
    candidates = [GaitParams.for_gait("tripod"), GaitParams.for_gait("wave")]
    long = convergence_times(state, candidates, formulation, CPGConfig(horizon_s=2.0))
    short = convergence_times(state, candidates, formulation, CPGConfig(horizon_s=0.3))
    assert long[0] == 0.0 and short[0] == 0.0
    assert 0.3 < long[1] <= 2.0 and math.isinf(short[1])
    assert horizon_filter(short, 0.3).tolist() == [True, False]
