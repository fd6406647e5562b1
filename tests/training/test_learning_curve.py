"""The RL learning curve's blocks, on a committed log."""

from __future__ import annotations

from pathlib import Path

import pytest

from training.learning_curve import block_means, plot_learning_curve, read_log, schedule_period

LOG = Path(__file__).resolve().parents[2] / "docs" / "results" / "rl" / "fig5_random_60min.csv"


def test_the_schedule_period_balances_the_variants():
    assert schedule_period(16, 33) == 33  # configs/rl.toml
    assert schedule_period(6, 3) == 1
    assert schedule_period(4, 6) == 3
    with pytest.raises(ValueError):
        schedule_period(0, 3)


def test_blocks_do_not_overlap_and_count_the_training_episodes():
    log = read_log(LOG)
    blocks = block_means(log, 33)
    assert [(b["first"], b["last"], b["complete"]) for b in blocks] == [
        (1, 33, True), (34, 66, True), (67, len(log), False)
    ]  # fmt: skip
    first = blocks[0]
    assert first["episodes"] == sum(r["episodes"] for r in log[:33])
    assert first["successes"] == round(sum(r["success_rate"] * r["episodes"] for r in log[:33]))
    assert first["success_low"] < first["success_rate"] < first["success_high"]
    assert first["return_low"] < first["return_mean"] < first["return_high"]


def test_the_curve_is_written(tmp_path):
    out = plot_learning_curve(read_log(LOG)[:40], tmp_path / "curve.png", 33)
    assert out.read_bytes()[:4] == b"\x89PNG"
