"""What the filter and s(P) did at a replan (sim.evaluation.choices), on scores made by the
real cpg.candidate_scores and on the committed paper-loop records."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cpg import candidate_scores
from sim.evaluation.choices import choice_counts, replan_choice

RECORDS = Path(__file__).resolve().parents[3] / "docs" / "results" / "paper"


def _replan(probs, t_p, **extra) -> dict:
    """A replan record as the proposed controller writes it (JSON: None for -inf/inf)."""
    scores = candidate_scores(np.asarray(probs, float), np.asarray(t_p, float))
    return {
        "t": 3.0,
        "candidates": len(probs),
        "survivors": int(np.isfinite(scores).sum()),
        "candidate_T_P": [float(v) if math.isfinite(v) else None for v in t_p],
        "candidate_s": [float(v) if math.isfinite(v) else None for v in scores],
        **extra,
    }


def test_a_hand_replan_where_the_filter_and_the_time_term_both_change_the_choice():
    # p = 0.4, 0.3, 0.2, 0.1; candidate 1 never converges; s = 0.3 + 0.05, 0.2 + 0.18,
    # 0.1 + 0.19: the most probable survivor is candidate 2, s(P) picks candidate 3
    choice = replan_choice(_replan([0.4, 0.3, 0.2, 0.1], [math.inf, 1.5, 0.2, 0.1]))
    assert (choice.candidates, choice.survivors) == (4, 3)
    assert choice.dropped and choice.filter_changed and choice.sp_changed


def test_a_replan_where_nothing_changed_and_one_where_everything_was_dropped():
    calm = replan_choice(_replan([0.5, 0.3, 0.2], [0.1, 0.1, 0.1]))
    assert not (calm.dropped or calm.filter_changed or calm.sp_changed)
    over = replan_choice(_replan([0.5, 0.5], [2.5, math.inf]))  # both over the 2 s horizon
    assert over.survivors == 0 and over.dropped and over.filter_changed
    assert not over.sp_changed  # s(P) chose nothing: the last parameters were kept
    assert replan_choice({"t": 0.0, "candidates": 0, "survivors": 0}) is None


def test_recomputed_choices_agree_with_the_probabilities_they_came_from():
    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(1, 9))
        probs = np.sort(rng.dirichlet(np.ones(n)))[::-1]  # sorted most probable first
        t_p = rng.uniform(0.0, 2.6, size=n)
        t_p[rng.uniform(size=n) < 0.15] = math.inf
        choice = replan_choice(_replan(probs, t_p))
        alive = np.flatnonzero(np.isfinite(t_p) & (t_p <= 2.0))
        assert choice.survivors == alive.size
        if alive.size == 0:
            assert choice.filter_changed and not choice.sp_changed
            continue
        best_p = alive[np.argmax(probs[alive])]
        best_s = alive[np.argmax(probs[alive] + 0.1 * (2.0 - t_p[alive]))]
        assert choice.filter_changed == (best_p != 0)
        assert choice.sp_changed == (best_s != best_p)


def test_recorded_flags_win_over_the_recomputation():
    replan = _replan([0.5, 0.3, 0.2], [0.1, 0.1, 0.1], sp_changed=True, filter_changed=False)
    assert replan_choice(replan).sp_changed  # as the controller said
    replan = _replan([0.5, 0.3, 0.2], [0.1, 0.1, 0.1], sp_changed=False)
    assert not replan_choice(replan).filter_changed  # the missing one is recomputed


def test_a_malformed_replan_names_the_field():
    replan = _replan([0.5, 0.5], [0.1, 0.2])
    replan["candidate_s"] = replan["candidate_s"][:1]
    with pytest.raises(ValueError, match="candidate_s: expected a list of 2 values"):
        replan_choice(replan)
    with pytest.raises(ValueError, match="survivors: expected 0..2, got 3"):
        replan_choice({**_replan([0.5, 0.5], [0.1, 0.2]), "survivors": 3})


@pytest.fixture(scope="module")
def paper_records():
    from gaitgraph.episode_store import read_records

    # the paper's loop: Kent et al. and proposed (the baseline is not compared here)
    return [r for r in read_records(RECORDS) if r["controller"] in ("kent2021", "proposed")]


def test_the_committed_paper_loop_records(paper_records):
    kent = [r for r in paper_records if r["controller"] == "kent2021"]
    proposed = [r for r in paper_records if r["controller"] == "proposed"]
    assert choice_counts(kent).scored == 0  # no filter: nothing scored
    counts = choice_counts(proposed)
    assert counts.replans == sum(len(r["replans"]) for r in proposed)
    assert counts.scored == counts.replans > 0  # proposed scores at every replan
    # no candidate was dropped, so the filter never changed the choice (issue 19 found
    # the same in the benchmark's 8,878 replans); s(P) did change it at some replans
    assert counts.dropped == counts.filter_changed == counts.no_survivor == 0
    assert 0 < counts.sp_changed < counts.scored
    assert counts.fraction("sp_changed") == counts.sp_changed / counts.scored
