"""The benchmark's config, terrain cells, tables and figure (SPEC §6.11)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import tomllib

from gaitgraph.benchmark import parse_benchmark, terrain_cells
from gaitgraph.benchmark_report import add_metrics, benchmark_rows, terrain_of
from gaitgraph.errors import UserError
from sim.evaluation.intervals import wilson
from sim.world.client import make_client
from sim.world.paths import builtin_path
from sim.world.robot import RobotGeometry
from sim.world.terrain import make_terrain

ROOT = Path(__file__).resolve().parents[2]
MASS = RobotGeometry().total_mass_kg


def benchmark_table() -> dict:
    with open(ROOT / "configs" / "benchmark.toml", "rb") as fh:
        return tomllib.load(fh)


def test_the_shipped_benchmark_has_the_fixed_levels_and_both_families():
    data = benchmark_table()
    spec = parse_benchmark(data["evaluate"]["benchmark"])
    assert spec.levels_m == (0.05, 0.10, 0.15, 0.20, 0.25)
    assert dict(spec.families)["ramp_along_path"].kind == "ramp_along_path"
    boards = dict(spec.families)["boards"]
    assert (boards.kind, boards.board_width_m) == ("boards", 0.0889)
    cells = terrain_cells(spec)
    assert [c.label for c in cells][:3] == ["flat", "ramp_along_path@0.05", "ramp_along_path@0.10"]
    assert len(cells) == 1 + 2 * 5
    assert data["evaluate"]["perception"] == "depth_camera"
    controllers = ["baseline", "kent2021", "proposed", "proposed_range", "kent2021_range",
                   "proposed_range_rl"]  # fmt: skip
    assert data["evaluate"]["controllers"] == controllers
    # the variants are the inference controllers with the benchmark-range graphs (the
    # GA-fitted ones and the RL fine-tune), shipped
    for name, base, graph in (("proposed_range", "proposed", "fig5_range"),
                              ("kent2021_range", "kent2021", "kent2021_range"),
                              ("proposed_range_rl", "proposed", "fig5_range_rl")):  # fmt: skip
        variant = data["evaluate"]["variants"][name]
        assert variant == {"controller": base, "graph": f"training/data/models/{graph}.json"}
        assert (ROOT / variant["graph"]).is_file()


@pytest.mark.parametrize("number", [1, 2, 3])
def test_every_cell_of_the_benchmark_puts_its_obstacles_where_the_config_says(number):
    path = builtin_path(number)
    client = make_client()
    try:
        for cell in terrain_cells(parse_benchmark(benchmark_table()["evaluate"]["benchmark"])):
            if cell.family == "flat":
                assert len(make_terrain(cell.config, path).obstacles) == 0
                continue
            terrain = make_terrain(cell.config, path)
            obstacles = terrain.obstacles
            assert len(obstacles) > 3
            if cell.family == "boards":
                np.testing.assert_array_equal(obstacles[:, 4], cell.level_m)
            else:  # ramp: heights up to the level, rising with arc length
                assert obstacles[:, 4].max() <= cell.level_m + 1e-12
                arcs = np.array([path.project(o[:2])[1] for o in obstacles])
                np.testing.assert_allclose(obstacles[:, 4], cell.level_m * arcs / path.length_m)
            client.resetSimulation()
            terrain.build(client)
            starts = np.c_[obstacles[:, :2], np.full(len(obstacles), 1.0)]
            ends = np.c_[obstacles[:, :2], np.full(len(obstacles), -0.1)]
            hits = client.rayTestBatch(starts.tolist(), ends.tolist())
            heights = np.array([h[3][2] for h in hits])
            assert np.all(heights >= obstacles[:, 4] - 1e-6), cell.label
            np.testing.assert_allclose(heights, terrain.height_at(obstacles[:, :2]), atol=1e-6)
    finally:
        client.disconnect()


@pytest.mark.parametrize(
    "table, key",
    [
        ({"levels_m": [], "families": {"b": {"kind": "boards"}}}, "levels_m"),
        ({"levels_m": [0.1, 0.05], "families": {"b": {"kind": "boards"}}}, "levels_m"),
        ({"levels_m": [0.1], "families": {"b": {"kind": "boards", "height": 1}}}, "height"),
        ({"levels_m": [0.1], "families": {"b": {"kind": "flat"}}}, "kind"),
        ({"levels_m": [0.1], "families": {"b": {"kind": "hills"}}}, "kind"),
        ({"levels_m": [0.1], "families": {}}, "families"),
        ({"levels_m": [0.1], "families": {"b": {"kind": "boards"}}, "flat": 1}, "flat"),
        ({"levels": [0.1]}, "levels"),
    ],
)
def test_bad_benchmark_tables_name_the_key(table, key):
    with pytest.raises(UserError, match=key):
        parse_benchmark(table)


def fake_record(controller, terrain, path, success, crosstrack, speed=0.3, errors=()):
    n = 11
    xs = np.linspace(0.0, speed * 10, n)
    return {
        "controller": controller,
        "terrain": terrain,
        "path": path,
        "success": success,
        "crosstrack_mean_m": crosstrack,
        "path_xy": [[0.0, 0.0], [3.0, 0.0]],
        "trajectory": [[float(t), float(x), 0.0, 0.0] for t, x in zip(range(n), xs)],
        "energy_J": 100.0,
        "replans": [{"E": e, "E_true": 0.0} for e in errors],
    }


def test_benchmark_rows_pool_paths_with_wilson_and_bootstrap_intervals():
    records = [
        fake_record("baseline", "flat", "1", True, 0.1, errors=(0.0, 0.01)),
        fake_record("baseline", "flat", "2", False, 0.3, errors=(0.02,)),
        fake_record("baseline", "boards@0.15", "1", False, 0.5),
        fake_record("baseline", "boards@0.15", "1", True, 0.7),
        fake_record("proposed", "boards@0.15", "1", True, 0.2),
    ]
    records = [
        add_metrics({**r, **dict(zip(("family", "level_m"), terrain_of(r)))}, MASS) for r in records
    ]
    rows = benchmark_rows(records)
    keys = [(r["controller"], r["family"], r["level_m"], r["path"]) for r in rows]
    assert keys == [
        ("baseline", "flat", 0.0, "1"),
        ("baseline", "flat", 0.0, "2"),
        ("baseline", "flat", 0.0, "all"),
        ("baseline", "boards", 0.15, "1"),
        ("baseline", "boards", 0.15, "all"),
        ("proposed", "boards", 0.15, "1"),
        ("proposed", "boards", 0.15, "all"),
    ]
    flat = rows[2]
    assert flat["episodes"] == 2
    assert (flat["success_rate"], flat["success_low"], flat["success_high"]) == wilson(1, 2)
    assert flat["crosstrack_mean_m"] == pytest.approx(0.2)
    # the percentile bootstrap of two values: resampled means are 0.1, 0.2 or 0.3 with
    # probabilities 1/4, 1/2, 1/4, so its 2.5 % and 97.5 % quantiles are the two values
    # (a cell that pooled one path only would give [0.1, 0.1] or [0.3, 0.3])
    assert flat["crosstrack_mean_m_low"] == pytest.approx(0.1)
    assert flat["crosstrack_mean_m_high"] == pytest.approx(0.3)
    assert flat["E_error_median_m"] == pytest.approx(0.01)
    assert flat["time_to_goal_s_n"] == 1  # only the success has a time to goal
    # cost of transport from energy and the walked distance (3 m)
    assert flat["cost_of_transport"] == pytest.approx(100.0 / (MASS * 9.81 * 3.0))
    assert rows == benchmark_rows(records)  # the bootstrap seeds are fixed per record set
    assert math.isnan(rows[3]["E_error_median_m"])


def test_filter_pass_rate_counts_scored_candidates_and_dropping_replans():
    record = fake_record("proposed", "boards@0.15", "1", True, 0.2)
    record["replans"] = [
        {"candidates": 4, "survivors": 4},
        {"candidates": 4, "survivors": 1},
        {"candidates": 4, "survivors": 0},  # nothing converged: the fallback ran
    ]
    baseline = fake_record("baseline", "boards@0.15", "1", True, 0.2)
    baseline["replans"] = [{"candidates": 0, "survivors": 0}]
    rows = benchmark_rows(
        [add_metrics({**r, **dict(zip(("family", "level_m"), terrain_of(r)))}, MASS)
         for r in (record, baseline)]
    )  # fmt: skip
    by_controller = {r["controller"]: r for r in rows if r["path"] == "all"}
    assert by_controller["proposed"]["filter_pass_rate"] == pytest.approx(5 / 12)
    assert by_controller["proposed"]["replans_dropping_fraction"] == pytest.approx(2 / 3)
    assert math.isnan(by_controller["baseline"]["filter_pass_rate"])


TINY = """
[evaluate]
controllers = ["baseline"]
paths = [1]
repeats = 2
seed = 0
executor = "serial"
time_limit_s = 4.0
perception = "depth_camera"
[evaluate.benchmark]
levels_m = [0.05]
[evaluate.benchmark.families.boards]
kind = "boards"
"""


def test_a_small_benchmark_runs_end_to_end_with_the_camera(tmp_path, cli_main, monkeypatch):
    def evaluate(*args):  # the command's main in this process (tests/conftest.py)
        code, stdout, stderr = cli_main("evaluate", *map(str, args))
        return SimpleNamespace(returncode=code, stdout=stdout, stderr=stderr)

    monkeypatch.chdir(ROOT)
    config = tmp_path / "tiny.toml"
    config.write_text(TINY)
    out = tmp_path / "bench"
    r = evaluate("--config", config, "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    cells = json.loads(r.stdout)["cells"]
    assert [(c["terrain"], c["episodes"]) for c in cells] == [("flat", 2), ("boards@0.05", 2)]
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [terrain_of(rec) for rec in records] == [("flat", 0.0)] * 2 + [("boards", 0.05)] * 2
    assert records[0]["seed"] == records[2]["seed"]  # a repeat's seed is shared by the cells
    for rec in records:
        assert 0.0 <= min(p["E"] for p in rec["replans"])
        m = add_metrics(rec, MASS)
        assert m["distance_m"] > 0.5  # the baseline walks ~0.5 m/s
        assert m["time_to_goal_s"] is None  # 4 s is too short for path 1
    boards = [p["E"] for rec in records[2:] for p in rec["replans"]]
    assert max(boards) == pytest.approx(0.05, abs=0.005)  # the camera saw the boards
    table = (out / "benchmark.md").read_text()
    assert "## flat" in table and "## boards" in table and "0 % [0, 66]" in table
    parsed = list(csv.DictReader(io.StringIO((out / "benchmark.csv").read_text())))
    assert len(parsed) == 4 and parsed[0]["success_high"] == f"{wilson(0, 2).high:.6g}"
    assert (out / "difficulty.png").stat().st_size > 10_000
    # one cell by its label; a family the table lacks is refused in one line
    r = evaluate("--config", config, "--terrains", "boards@0.05", "--repeats", "1",
                 "--out", tmp_path / "one", "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert [c["terrain"] for c in json.loads(r.stdout)["cells"]] == ["boards@0.05"]
    r = evaluate("--config", config, "--terrains", "gravel@0.07", "--out", tmp_path / "bad")
    assert r.returncode == 2 and "gravel@0.07" in r.stderr and "Traceback" not in r.stderr


def test_the_same_records_give_the_same_interval_in_every_row_and_table():
    from gaitgraph.report import table1_intervals_markdown
    from sim.evaluation.intervals import bootstrap_records

    records = [
        {**fake_record("proposed", "boards@0.15", "1", i % 3 > 0, 0.1 + 0.05 * i), "seed": i}
        for i in range(8)
    ]
    records = [
        add_metrics({**r, **dict(zip(("family", "level_m"), terrain_of(r)))}, MASS) for r in records
    ]
    per_path, pooled = benchmark_rows(records)  # one path: both rows are over the same records
    assert (per_path["path"], pooled["path"]) == ("1", "all")
    for key in ("crosstrack_mean_m", "cost_of_transport", "crosstrack_mean_m_success"):
        for end in ("", "_low", "_high"):
            assert per_path[key + end] == pooled[key + end]
    mean, low, high = bootstrap_records(records, "crosstrack_mean_m")
    assert (pooled["crosstrack_mean_m_low"], pooled["crosstrack_mean_m_high"]) == (low, high)
    assert f"{mean:.2f} [{low:.2f}, {high:.2f}] m" in table1_intervals_markdown(records)
    # successes only: the mean over the successful episodes
    won = [r["crosstrack_mean_m"] for r in records if r["success"]]
    assert pooled["crosstrack_mean_m_success"] == pytest.approx(np.mean(won))
    assert pooled["failures_other"] + pooled["failures_time_limit"] == 3
