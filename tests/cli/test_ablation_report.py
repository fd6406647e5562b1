"""The ablation report (gaitgraph.ablation_report) and its config table, on the committed
paper-loop records (kent2021 and proposed run on the same paths, terrains and seeds)."""

from __future__ import annotations

import csv
import io
import math
import random
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import binomtest

from gaitgraph.ablation_config import Comparison, parse_ablation
from gaitgraph.ablation_report import (
    ablation_csv,
    ablation_markdown,
    choice_rows,
    comparison_rows,
    pair_records,
    write_ablation,
)

RECORDS = Path(__file__).resolve().parents[2] / "docs" / "results" / "paper"
KENT_TO_PROPOSED = Comparison("controller", "paper loop", "kent2021", "proposed")


@pytest.fixture(scope="module")
def records():
    from gaitgraph.episode_store import read_records

    # the paper's loop: Kent et al. and proposed (the baseline is not compared here)
    return [r for r in read_records(RECORDS) if r["controller"] in ("kent2021", "proposed")]


@pytest.fixture(scope="module")
def rows(records):
    return comparison_rows(records, [KENT_TO_PROPOSED], resamples=2000)


def test_parse_ablation_reads_the_comparisons_in_file_order():
    table = {
        "comparisons": [
            {"effect": "s(P) scoring", "family": "leave-one-out", "reference": "proposed",
             "variant": "proposed_no_sp"},
            {"effect": "legacy CPG", "family": "leave-one-out", "reference": "proposed",
             "variant": "proposed_legacy_cpg"},
        ]
    }  # fmt: skip
    comparisons = parse_ablation(table)
    assert comparisons == (
        Comparison("s(P) scoring", "leave-one-out", "proposed", "proposed_no_sp"),
        Comparison("legacy CPG", "leave-one-out", "proposed", "proposed_legacy_cpg"),
    )


@pytest.mark.parametrize(
    "table, message",
    [
        ({}, r"\[ablation\]\.comparisons: expected one or more"),
        ({"comparisons": []}, r"expected one or more"),
        ({"comparisons": [], "variants": {}}, r"\[ablation\]: unknown key 'variants'"),
        ({"comparisons": ["x"]}, r"comparisons\[0\]: expected a table"),
        ({"comparisons": [{"effect": "e", "family": "f", "reference": "a"}]},
         r"comparisons\[0\]\.variant: expected a non-empty string, got None"),
        ({"comparisons": [{"effect": "e", "family": "f", "reference": "a", "variant": "b",
                           "colour": "red"}]}, r"comparisons\[0\]: unknown key 'colour'"),
        ({"comparisons": [{"effect": "e", "family": "f", "reference": "a", "variant": "a"}]},
         r"reference and variant are both 'a'"),
        ({"comparisons": [{"effect": "e", "family": "f", "reference": "a", "variant": "b"},
                          {"effect": "g", "family": "f", "reference": "a", "variant": "b"}]},
         r"comparisons\[1\]: compares 'b' with 'a' again \(as \[ablation\]\.comparisons\[0\]\)"),
    ],
)  # fmt: skip
def test_parse_ablation_names_what_is_wrong(table, message):
    with pytest.raises(ValueError, match=message):
        parse_ablation(table)


def test_pairs_are_matched_by_path_terrain_and_seed(records):
    pairs = pair_records(records, "kent2021", "proposed")
    assert len(pairs) == 120  # 3 paths × 2 terrains × 20 seeds, the same in both
    for key, a, b in pairs:
        assert (a["controller"], b["controller"]) == ("kent2021", "proposed")
        assert (str(a["path"]), a["terrain"], a["seed"]) == (
            str(b["path"]),
            b["terrain"],
            b["seed"],
        )
        assert key == (str(a["path"]), a["terrain"], "none", a["seed"])


def test_pooled_rows_agree_with_a_direct_count_of_the_records(records, rows):
    pooled = [r for r in rows if r["path"] == "all"]
    assert [r["terrain"] for r in pooled] == ["flat", "nonflat"]
    for row in pooled:
        kent = {
            (r["path"], r["seed"]): r
            for r in records
            if r["controller"] == "kent2021" and r["terrain"] == row["terrain"]
        }
        prop = {(r["path"], r["seed"]): r for r in records
                if r["controller"] == "proposed" and r["terrain"] == row["terrain"]}  # fmt: skip
        assert row["pairs"] == len(kent) == 60 and row["unpaired"] == 0
        only_a = sum(kent[k]["success"] and not prop[k]["success"] for k in kent)
        only_b = sum(prop[k]["success"] and not kent[k]["success"] for k in kent)
        assert (row["only_a"], row["only_b"]) == (only_a, only_b)
        assert row["success_a"] == pytest.approx(np.mean([kent[k]["success"] for k in kent]))
        assert row["success_diff"] == pytest.approx((only_b - only_a) / 60)
        assert row["success_p"] == pytest.approx(binomtest(only_a, only_a + only_b).pvalue)
        d = [prop[k]["crosstrack_mean_m"] - kent[k]["crosstrack_mean_m"] for k in kent]
        assert row["crosstrack_diff"] == pytest.approx(np.mean(d))
        assert row["crosstrack_diff_low"] < np.mean(d) < row["crosstrack_diff_high"]
        assert row["cot_n"] == 60


def test_the_paper_loop_finding_of_issue_19_is_reproduced_per_path(rows):
    # issue 19: in the paper's loop, Kent et al. is significantly better than proposed on
    # flat path 1 (0.08 vs 0.38 m crosstrack)
    row = next(r for r in rows if (r["terrain"], r["path"]) == ("flat", "1"))
    assert (row["crosstrack_a"], row["crosstrack_b"]) == pytest.approx((0.08, 0.38), abs=0.005)
    assert row["crosstrack_diff_low"] > 0 and row["crosstrack_significant"]
    assert row["holm_family"] == "per-path" and row["holm_m"] == 18  # 6 cells × 3 tests


def test_holm_is_applied_over_the_whole_pooled_family(rows):
    from sim.evaluation.paired import holm

    pooled = [r for r in rows if r["path"] == "all"]
    tests = ("success", "crosstrack", "cot")
    raw = [r[f"{t}_p"] for r in pooled for t in tests]
    adjusted = [r[f"{t}_p_holm"] for r in pooled for t in tests]
    assert adjusted == pytest.approx(list(holm(raw)))
    assert all(r["holm_m"] == 6 and r["holm_family"] == "pooled" for r in pooled)
    for r in pooled:
        for t in tests:
            assert r[f"{t}_p_holm"] >= r[f"{t}_p"]
            assert r[f"{t}_significant"] == (r[f"{t}_p_holm"] < 0.05)


def test_the_same_records_give_the_same_numbers_in_any_order_and_any_company(records, rows):
    shuffled = list(records)
    random.Random(4).shuffle(shuffled)
    again = comparison_rows(shuffled, [KENT_TO_PROPOSED], resamples=2000)
    # rows follow the records' order of terrains; their numbers do not depend on it
    assert sorted(ablation_csv(again).splitlines()) == sorted(ablation_csv(rows).splitlines())
    # another comparison beside it changes the Holm family, not the intervals
    both = comparison_rows(
        records, [KENT_TO_PROPOSED, Comparison("reverse", "x", "proposed", "kent2021")], 2000
    )
    first = [r for r in both if r["effect"] == "controller"]
    for old, new in zip(rows, first, strict=True):
        for key in ("success_diff_low", "crosstrack_diff_low", "cot_diff_high", "cot_p"):
            assert old[key] == new[key]
    reverse = [r for r in both if r["effect"] == "reverse"]
    for old, new in zip(rows, reverse, strict=True):  # B − A mirrored
        assert new["crosstrack_diff"] == pytest.approx(-old["crosstrack_diff"])
        assert new["success_diff_low"] == pytest.approx(-old["success_diff_high"])
        assert new["success_p"] == old["success_p"] and new["cot_p"] == old["cot_p"]


def test_markdown_marks_significance_only_where_the_adjusted_p_is_below_005(rows, records):
    md = ablation_markdown(rows, choice_rows(records))
    table = [line for line in md.splitlines() if line.startswith("| controller:")]
    assert len(table) == 2  # pooled rows only, one per terrain
    for line, row in zip(table, [r for r in rows if r["path"] == "all"], strict=True):
        cells = [c.strip() for c in line.strip("|").split("|")]
        for column, test in ((6, "success"), (8, "crosstrack"), (10, "cot")):
            assert cells[column].startswith("**") == row[f"{test}_significant"], (line, test)
        assert "**" not in cells[5]  # the raw McNemar p is never marked
    assert "m = 6 tests" in md
    assert "| proposed | flat |" in md and "| kent2021 |" not in md  # only filtering variants


def test_write_ablation_writes_the_four_files(records, tmp_path):
    files = write_ablation(records, [KENT_TO_PROPOSED], tmp_path / "out", resamples=1000)
    assert [f.name for f in files] == [
        "ablation.md", "ablation.csv", "ablation_replans.csv", "forest.png"
    ]  # fmt: skip
    assert files[3].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and files[3].stat().st_size > 10_000
    table = list(csv.DictReader(io.StringIO(files[1].read_text())))
    assert len(table) == 2 + 6  # pooled per terrain, then per terrain × path
    assert {r["path"] for r in table} == {"all", "1", "2", "3"}
    replans = list(csv.DictReader(io.StringIO(files[2].read_text())))
    assert {r["variant"] for r in replans} == {"proposed"}
    pooled = [r for r in replans if r["path"] == "all"]
    assert sum(int(r["scored"]) for r in pooled) == sum(
        len(r["replans"]) for r in records if r["controller"] == "proposed"
    )
    assert all(int(r["dropped"]) == 0 for r in replans)  # the filter never dropped one
    assert all(0 < float(r["sp_changed_fraction"]) < 1 for r in replans)


def test_undefined_metrics_are_left_out_of_the_pairs_and_nan_is_an_empty_field(records):
    trimmed = [dict(r) for r in records if r["terrain"] == "flat" and r["path"] == "1"]
    for r in trimmed[:3]:
        r["cost_of_transport"] = None  # a robot that did not move has no CoT
    rows = comparison_rows(trimmed, [KENT_TO_PROPOSED], resamples=1000)
    undefined = {r["seed"] for r in trimmed[:3]}
    assert rows[0]["cot_n"] == 20 - len(undefined) and rows[0]["crosstrack_n"] == 20
    empty = [dict(r, crosstrack_mean_m=None) for r in trimmed]
    row = comparison_rows(empty, [KENT_TO_PROPOSED], resamples=1000)[0]
    assert row["crosstrack_n"] == 0 and math.isnan(row["crosstrack_diff"])
    assert math.isnan(row["crosstrack_p_holm"]) and row["holm_m"] == 2  # left out of m
    line = ablation_csv([row]).splitlines()[1].split(",")
    header = ablation_csv([row]).splitlines()[0].split(",")
    assert line[header.index("crosstrack_diff")] == ""


def test_bad_records_and_comparisons_are_named(records):
    with pytest.raises(ValueError, match=r"comparisons\[0\]\.variant: no episode records of "
                                         r"controller 'proposed_no_sp'"):  # fmt: skip
        comparison_rows(records, [Comparison("s(P)", "loo", "proposed", "proposed_no_sp")])
    with pytest.raises(ValueError, match=r"records\[240\]: a second episode of controller"):
        comparison_rows([*records, records[0]], [KENT_TO_PROPOSED])
    with pytest.raises(ValueError, match=r"records\[0\]: missing field 'seed'"):
        comparison_rows([{"controller": "kent2021", "path": "1", "terrain": "flat"}], [])


def test_holm_within_each_comparison_family(records):
    comparisons = [KENT_TO_PROPOSED, Comparison("reverse", "check", "proposed", "kent2021")]
    rows = comparison_rows(records, comparisons, 1000, holm_scope="family")
    pooled = [r for r in rows if r["path"] == "all"]
    assert {(r["family"], r["holm_family"], r["holm_m"]) for r in pooled} == {
        ("paper loop", "pooled: paper loop", 6), ("check", "pooled: check", 6)
    }  # fmt: skip
    overall = comparison_rows(records, comparisons, 1000)
    for each, whole in zip(rows, overall, strict=True):
        assert each["success_p_holm"] <= whole["success_p_holm"]  # a smaller family
    md = ablation_markdown(rows, [])
    assert "within each comparison family (paper loop: m = 6, check: m = 6)" in md
    with pytest.raises(ValueError, match="holm_scope: expected one of"):
        comparison_rows(records, comparisons, 1000, holm_scope="path")


def test_old_records_without_cost_of_transport_get_it_from_the_mass(records, tmp_path):
    from sim.world.robot import RobotGeometry

    old = [{k: v for k, v in r.items() if k != "cost_of_transport"} for r in records]
    old = [r for r in old if r["terrain"] == "flat"]
    assert comparison_rows(old, [KENT_TO_PROPOSED], 1000)[0]["cot_n"] == 0
    mass = RobotGeometry().total_mass_kg
    write_ablation(old, [KENT_TO_PROPOSED], tmp_path, resamples=1000, mass_kg=mass)
    table = list(csv.DictReader(io.StringIO((tmp_path / "ablation.csv").read_text())))
    assert int(table[0]["cot_n"]) == 60
    committed = comparison_rows([r for r in records if r["terrain"] == "flat"],
                                [KENT_TO_PROPOSED], 1000)[0]  # fmt: skip
    assert float(table[0]["cot_diff"]) == pytest.approx(committed["cot_diff"], rel=1e-4)


def test_success_can_be_read_from_another_rule_s_field(records):
    flat = [dict(r, success_wide=r["crosstrack_mean_m"] < 0.3) for r in records
            if r["terrain"] == "flat"]  # fmt: skip
    row = comparison_rows(flat, [KENT_TO_PROPOSED], 1000, success_field="success_wide")[0]
    kent = [r["success_wide"] for r in flat if r["controller"] == "kent2021"]
    assert row["success_field"] == "success_wide"
    assert row["success_a"] == pytest.approx(np.mean(kent))
    assert "Success: the records' `success_wide` field." in ablation_markdown([row], [])
    with pytest.raises(ValueError, match="missing field 'success_wide'"):
        comparison_rows(records, [KENT_TO_PROPOSED], 1000, success_field="success_wide")
