"""Evaluation reports (Table I / II layouts and path plots) from real episodes."""

from __future__ import annotations

import csv
import io
import json

import pytest

from gaitgraph.report import cell_table, table1_csv, table1_markdown, table2_markdown


def _rec(controller, path, terrain, err, success, condition=None):
    rec = {
        "controller": controller,
        "path": path,
        "terrain": terrain,
        "crosstrack_mean_m": err,
        "success": success,
        "path_xy": [[0, 0], [1, 0]],
        "trajectory": [[0, 0, 0, 0], [1, 1, 0, 0]],
    }
    if condition:
        rec["condition"] = condition
    return rec


def test_cells_average_episode_means_and_count_successes():
    recs = [
        _rec("proposed", "1", "flat", 0.1, True),
        _rec("proposed", "1", "flat", 0.3, False),
        _rec("baseline", "1", "flat", None, False),
    ]
    cells = cell_table(recs)
    assert cells[("proposed", "1", "flat")]["crosstrack_mean_m"] == pytest.approx(0.2)
    assert cells[("proposed", "1", "flat")]["success_rate"] == 0.5
    assert cells[("baseline", "1", "flat")]["crosstrack_mean_m"] is None


def test_table1_has_the_paper_layout():
    recs = [
        _rec(c, p, t, 0.25, True)
        for t in ("flat", "nonflat")
        for c in ("baseline", "kent2021", "proposed")
        for p in ("1", "2", "3")
    ]
    md = table1_markdown(recs)
    assert md.index("**Flat Terrain**") < md.index("**Non-flat Terrain**")
    assert "| Kent et al. [7] | 0.25 m (100) | 0.25 m (100) | 0.25 m (100) |" in md
    assert "| | Path 1 | Path 2 | Path 3 |" in md
    assert len(table1_csv(recs).splitlines()) == 1 + 18


def test_table1_intervals_are_wilson_and_a_seeded_bootstrap():
    from gaitgraph.report import table1_intervals_markdown
    from sim.evaluation.intervals import wilson

    recs = [_rec("proposed", "1", "flat", e, s) for e, s in ((0.1, True), (0.3, False))] * 5
    md = table1_intervals_markdown(recs)
    rate, low, high = wilson(5, 10)
    assert "0.20 [" in md and f"50 % [{100 * low:.0f}, {100 * high:.0f}]" in md
    assert md == table1_intervals_markdown(recs)  # the bootstrap seed is fixed per cell
    row = next(line for line in md.splitlines() if line.startswith("| Proposed"))
    err_low, err_high = (float(v) for v in row.split("[")[1].split("]")[0].split(","))
    assert 0.1 <= err_low <= 0.2 <= err_high <= 0.3


def test_table2_rows_are_conditions():
    recs = [
        _rec("proposed", "1", "flat", 0.1, True, "none"),
        _rec("proposed", "1", "flat", 0.4, False, "weak actuators"),
    ]
    md = table2_markdown(recs)
    assert "| none | 0.10 m (100) |" in md
    assert "| weak actuators | 0.40 m (0) |" in md


def test_evaluate_with_fault_conditions_writes_table2(tmp_path, cli_main):
    cfg = tmp_path / "faults.toml"
    cfg.write_text(
        '[evaluate]\ncontrollers = ["baseline"]\npaths = [1]\nterrains = ["flat"]\n'
        'repeats = 1\ntime_limit_s = 6.0\nexecutor = "serial"\n'
        '[[evaluate.conditions]]\nname = "none"\n'
        '[[evaluate.conditions]]\nname = "weak"\ntorque_scale = 0.5\n'
    )
    out = tmp_path / "res"
    code, _, err = cli_main("evaluate", "--config", str(cfg), "--out", str(out), "--json")
    assert code == 0, err
    # the folder records the command as main() was given it, not the test runner's argv
    manifest = json.loads((out / "settings.json").read_text())
    assert manifest["command"] == ["evaluate", "--config", str(cfg), "--out", str(out), "--json"]
    recs = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [rec["condition"] for rec in recs] == ["none", "weak"]
    table2 = (out / "table2.md").read_text()
    assert "| weak |" in table2
    assert (out / "paths_flat.png").read_bytes()[:4] == b"\x89PNG"
    # `gaitgraph report` rebuilds table2.md from the records alone
    (out / "table2.md").unlink()
    (out / "paths_flat.png").unlink()
    code, _, err = cli_main("report", str(out))
    assert code == 0, err
    assert (out / "table2.md").read_text() == table2
    assert (out / "paths_flat.png").read_bytes()[:4] == b"\x89PNG"


def test_an_unknown_condition_key_exits_2_naming_it(tmp_path, cli_main):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(
        '[evaluate]\ncontrollers = ["baseline"]\n'
        '[[evaluate.conditions]]\nname = "x"\ntorque = 0.5\n'
    )
    code, _, err = cli_main("evaluate", "--config", str(cfg), "--out", str(tmp_path / "o"))
    assert code == 2
    assert "torque" in err and "Traceback" not in err


def test_report_of_committed_records_has_the_rules_and_obstacles(tmp_path):
    """A slice of docs/results/paper (two controllers, path 3) rebuilt: the success rules'
    block, the censoring note, success_rules.md and a path plot with its obstacles."""
    from pathlib import Path

    from gaitgraph.episode_store import read_records
    from gaitgraph.evaluation import write_results

    folder = Path(__file__).resolve().parents[2] / "docs" / "results" / "paper"
    records = [
        r
        for r in read_records(folder)
        if r["path"] == "3" and r["controller"] in ("kent2021", "proposed")
    ]
    (tmp_path / "settings.json").write_text((folder / "settings.json").read_text())
    write_results(records, tmp_path)
    md = (tmp_path / "table1.md").read_text()
    assert "**Success under the three rules**" in md and "(c " in md
    rows = list(csv.DictReader(io.StringIO((tmp_path / "table1.csv").read_text())))
    assert {"success_end_0.5m_pct", "success_progress_98_pct"} <= set(rows[0])
    for row in rows:  # every primary success is within 0.5 m of the end too
        assert float(row["success_end_0.5m_pct"]) >= float(row["success_pct"])
    assert "Censored:" in (tmp_path / "success_rules.md").read_text()
    assert "Success under the alternative rules" in (tmp_path / "table1_intervals.md").read_text()
    assert (tmp_path / "paths_nonflat.png").stat().st_size > 10_000
