"""Verdicts of two controllers' success under several rules."""

from __future__ import annotations

from sim.evaluation.intervals import wilson
from sim.evaluation.rule_changes import verdict, verdict_changes, verdict_changes_markdown

RULES = ("primary", "end_0.5m")


def test_verdict_is_by_overlap_of_the_intervals():
    assert verdict(wilson(20, 20), wilson(2, 20)) == ">"
    assert verdict(wilson(2, 20), wilson(20, 20)) == "<"
    assert verdict(wilson(19, 20), wilson(15, 20)) == "≈"


def test_a_change_is_listed_and_an_unchanged_pair_is_not():
    entries = [
        {"cell": "flat, 1", "controller": "A", "success": {"primary": wilson(20, 20),
                                                           "end_0.5m": wilson(20, 20)}},
        {"cell": "flat, 1", "controller": "B", "success": {"primary": wilson(5, 20),
                                                           "end_0.5m": wilson(19, 20)}},
        {"cell": "flat, 2", "controller": "A", "success": {"primary": wilson(20, 20),
                                                           "end_0.5m": wilson(20, 20)}},
        {"cell": "flat, 2", "controller": "B", "success": {"primary": wilson(2, 20),
                                                           "end_0.5m": wilson(3, 20)}},
    ]  # fmt: skip
    changes = verdict_changes(entries, RULES)
    assert [(c["cell"], c["verdicts"]) for c in changes] == [
        ("flat, 1", {"primary": ">", "end_0.5m": "≈"})
    ]
    md = verdict_changes_markdown(changes, RULES)
    assert "| flat, 1 | A | B | 100 % [84, 100] > 25 % [11, 47] |" in md
    assert verdict_changes_markdown([], RULES).startswith("No verdict changes")
