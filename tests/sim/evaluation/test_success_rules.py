"""Success under the primary rule and the two alternatives, and failure modes, from records."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitgraph.episode_store import read_records
from sim.evaluation.failure_modes import (
    end_progress_fraction,
    failure_counts,
    failure_mode,
    height_summary,
)
from sim.evaluation.success_rules import (
    progress_m,
    stopped_at_goal,
    success_flags,
    success_under,
)

ROOT = Path(__file__).resolve().parents[3]
STRAIGHT = [[0.0, 0.0], [2.5, 0.0], [5.0, 0.0]]  # 5 m: 98 % = 4.9 m


def record(xy, success=False, reason="time_limit"):
    rows = [[0.1 * i, float(x), float(y), 0.0] for i, (x, y) in enumerate(xy)]
    return {"path_xy": STRAIGHT, "trajectory": rows, "success": success, "failure_reason": reason}


def test_within_half_a_metre_of_the_end_but_short_of_98_percent():
    flags = success_flags(record([(0, 0), (2, 0), (4.6, 0.1)]))
    assert flags == {"primary": False, "end_0.5m": True, "progress_98": False}


def test_progress_counts_only_within_half_a_metre_of_the_path():
    # at x = 4.95 but 0.6 m off the path: no progress there, and not near the end either
    assert success_flags(record([(0, 0), (4.95, 0.6)]))["progress_98"] is False
    flags = success_flags(record([(0, 0), (4.95, 0.4)]))
    assert flags["progress_98"] and flags["end_0.5m"]


def test_progress_never_decreases():
    progress, length = progress_m(record([(0, 0), (3, 0), (1, 0), (3.5, 0.2)]))
    assert length == pytest.approx(5.0)
    assert progress.tolist() == pytest.approx([0.0, 3.0, 3.0, 3.5])
    assert end_progress_fraction(record([(0, 0), (3, 0), (1, 0)])) == pytest.approx(0.6)


def test_an_episode_that_tipped_counts_only_if_it_got_there_before():
    late = record([(0, 0), (4.0, 0), (5.0, 0)], reason="tipped_over")  # the tipping row
    early = record([(0, 0), (4.9, 0), (5.0, 0)], reason="tipped_over")
    assert not success_flags(late)["end_0.5m"]
    assert success_flags(early)["end_0.5m"]


def test_the_primary_rule_is_the_records_flag_and_unknown_rules_are_refused():
    rec = record([(0, 0), (4.8, 0)], success=True, reason=None)
    assert success_under(rec, "primary")
    assert stopped_at_goal(rec)  # ended in the 0.3 m disc before 98 %: censored ...
    assert success_under(rec, "progress_98")  # ... and counted as a success
    unfinished = record([(0, 0), (4.8, 0)], success=False)  # the same rows, not stopped
    assert not success_under(unfinished, "progress_98")
    assert not stopped_at_goal(record([(0, 0), (4.8, 0)]))  # not a primary success
    with pytest.raises(ValueError, match="rule: expected one of"):
        success_under(rec, "end_1m")
    with pytest.raises(ValueError, match="path_xy"):
        success_flags({"trajectory": [], "success": True})


def test_on_the_committed_records_a_primary_success_shows_in_its_trajectory():
    records = read_records(ROOT / "docs" / "results" / "paper")
    won = [r for r in records if r["success"]]
    assert len(won) > 100
    for r in won:
        flags = success_flags(r)
        assert flags["end_0.5m"], (r["controller"], r["path"], r["seed"])
        # the env stops at the 0.3 m disc: no progress >= 98 % means censored there
        assert flags["progress_98"] or stopped_at_goal(r)
        xy = np.asarray(r["trajectory"])[:, 1:3]
        assert np.min(np.hypot(*(xy - np.asarray(r["path_xy"])[-1]).T)) <= 0.3 + 1e-6
    # and a failure under the primary rule is one under the 0.3 m disc: no row inside it
    for r in records:
        if not r["success"] and r["failure_reason"] == "time_limit":
            xy = np.asarray(r["trajectory"])[:, 1:3]
            assert np.min(np.hypot(*(xy - np.asarray(r["path_xy"])[-1]).T)) > 0.3 - 0.05


def test_failure_modes_and_heights_of_a_cell():
    recs = [
        {"success": True, "failure_reason": None},
        {"success": False, "failure_reason": "stuck"},
        {"success": False, "failure_reason": "tipped_over"},
        {"success": False, "failure_reason": "nan_state"},
        {"success": False, "failure_reason": "time_limit"},
    ]
    assert [failure_mode(r) for r in recs] == ["success", "stuck", "tipped", "other", "time_limit"]
    assert failure_counts(recs) == {"stuck": 1, "time_limit": 1, "tipped": 1, "other": 1}
    replans = [{"params": {"b": b, "h": 0.2}} for b in (0.05, 0.05, 0.1, 0.2)]
    summary = height_summary([{"replans": replans}], level_m=0.05)
    assert summary["b_le_level_fraction"] == pytest.approx(0.5)
    assert summary["b_median_m"] == pytest.approx(0.075)
    assert summary["h_p90_m"] == pytest.approx(0.2)
    assert summary["replans_with_b"] == 4
    assert np.isnan(height_summary([], 0.1)["b_median_m"])


def test_progress_is_the_running_maximum_of_sim_world_paths_projection():
    from sim.world.paths import Path as SimPath

    rec = next(r for r in read_records(ROOT / "docs" / "results" / "paper") if not r["success"])
    path = SimPath("p", np.asarray(rec["path_xy"], dtype=float))
    expected, best = [], 0.0
    for _, x, y, _ in rec["trajectory"][::7]:
        dist, s = path.project((x, y))
        best = max(best, s) if dist <= 0.5 else best
        expected.append(best)
    progress, length = progress_m({**rec, "trajectory": rec["trajectory"][::7]})
    assert length == pytest.approx(path.length_m)
    np.testing.assert_allclose(progress, expected, atol=1e-9)
