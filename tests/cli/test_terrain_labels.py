"""``--terrains`` names any terrain family at any level (``boards@0.15``), the family's
parameters from configs (gaitgraph.benchmark.terrain_cell, gaitgraph.protocol), without a
benchmark table; a bad item is refused in one line naming it and the known families."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import tomllib

from gaitgraph.benchmark import (
    BENCHMARK_CONFIG,
    cell_label,
    parse_benchmark,
    shipped_families,
    terrain_cells,
)
from gaitgraph.errors import UserError
from gaitgraph.protocol import EvaluationSettings, plan_episodes, result_settings

ROOT = Path(__file__).resolve().parents[2]


def _settings(terrains: tuple[str, ...], **extra) -> EvaluationSettings:
    return EvaluationSettings(
        controllers=("baseline",), paths=("1",), terrains=terrains, repeats=2, **extra
    )


def _benchmark_families() -> dict:
    with open(ROOT / "configs" / "benchmark.toml", "rb") as fh:
        table = tomllib.load(fh)["evaluate"]["benchmark"]
    return dict(parse_benchmark(table).families)


def test_the_families_come_from_the_shipped_benchmark_config():
    assert BENCHMARK_CONFIG == ROOT / "configs" / "benchmark.toml"
    assert shipped_families() == _benchmark_families()
    assert set(shipped_families()) == {"ramp_along_path", "boards"}


def test_any_family_at_any_level_without_a_benchmark_table():
    planned = plan_episodes(_settings(("flat", "boards@0.15", "ramp_along_path@0.20", "nonflat")))
    labels = [ep.key[2] for ep in planned]
    assert (
        labels
        == ["flat"] * 2 + ["boards@0.15"] * 2 + ["ramp_along_path@0.20"] * 2 + ["nonflat"] * 2
    )
    families = _benchmark_families()
    by_label = {ep.key[2]: ep.config.terrain for ep in planned}
    for label, family, level in (("boards@0.15", "boards", 0.15),
                                 ("ramp_along_path@0.20", "ramp_along_path", 0.20)):  # fmt: skip
        terrain = by_label[label]
        expected = dataclasses.replace(families[family], obstacle_height_m=level)
        # every family parameter from the config, the level as the height, seeded per repeat
        assert dataclasses.replace(terrain, seed=None) == expected
        assert terrain.seed is not None
    assert by_label["flat"].kind == "flat"
    # a level the benchmark never had is one too, in the results settings under its label
    planned = plan_episodes(_settings(("boards@0.125",)))
    assert planned[0].key[2] == "boards@0.125"
    assert result_settings(planned)["terrain.boards@0.125.obstacle_height_m"] == 0.125


def test_the_same_cell_is_the_same_terrain_with_or_without_the_benchmark_table():
    with open(ROOT / "configs" / "benchmark.toml", "rb") as fh:
        table = tomllib.load(fh)["evaluate"]["benchmark"]
    alone = plan_episodes(_settings(("boards@0.10",)))
    with_table = plan_episodes(_settings(("boards@0.10",), benchmark=table))
    assert [ep.config.terrain for ep in alone] == [ep.config.terrain for ep in with_table]
    assert [ep.key for ep in alone] == [ep.key for ep in with_table]
    assert result_settings(alone) == result_settings(with_table)  # one results folder fits both


def test_a_benchmark_table_takes_its_own_families_at_any_level():
    table = {
        "levels_m": [0.05],
        "flat": True,
        "families": {"planks": {"kind": "boards", "board_width_m": 0.2}},
    }
    planned = plan_episodes(_settings(("flat", "planks@0.05", "planks@0.3"), benchmark=table))
    terrains = {ep.key[2]: ep.config.terrain for ep in planned}
    assert list(terrains) == ["flat", "planks@0.05", "planks@0.30"]
    assert terrains["planks@0.30"].board_width_m == 0.2
    assert terrains["planks@0.30"].obstacle_height_m == 0.3
    with pytest.raises(UserError, match="'boards@0.1'.*planks@LEVEL"):
        plan_episodes(_settings(("boards@0.1",), benchmark=table))  # not a family of its table


@pytest.mark.parametrize(
    "item, words",
    [
        ("mud@0.1", ["'mud@0.1'", "boards", "ramp_along_path", "flat", "nonflat"]),
        ("mud", ["'mud'", "boards", "ramp_along_path"]),
        ("boards@0", ["'boards@0'", "> 0"]),
        ("boards@-0.1", ["'boards@-0.1'", "> 0"]),
        ("boards@x", ["'boards@x'", "> 0"]),
        ("boards@nan", ["'boards@nan'", "> 0"]),
        ("boards@", ["'boards@'", "> 0"]),
    ],
)
def test_a_bad_item_is_refused_naming_it_and_the_families(item, words):
    with pytest.raises(UserError) as err:
        plan_episodes(_settings(("flat", item)))
    for word in words:
        assert word in str(err.value)


def test_the_command_refuses_a_bad_item_in_one_line(cli_main, tmp_path):
    code, out, err = cli_main(
        "evaluate", "--controllers", "baseline", "--terrains", "flat,boards@0.15,gravel@0.1",
        "--out", str(tmp_path / "bad"),
    )  # fmt: skip
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "'gravel@0.1'" in lines[0] and "boards" in lines[0]
    assert "Traceback" not in err and not (tmp_path / "bad").exists()


def test_labels_keep_two_decimals_and_never_merge_two_levels():
    assert cell_label("boards", 0.15) == "boards@0.15"
    assert cell_label("boards", 0.1) == "boards@0.10"
    assert cell_label("boards", 0.125) == "boards@0.125"
    assert cell_label("boards", 0.12) != cell_label("boards", 0.125)
    spec = parse_benchmark(
        {"levels_m": [0.05, 0.1, 0.25], "families": {"boards": {"kind": "boards"}}}
    )
    assert [c.label for c in terrain_cells(spec)] == [
        "flat", "boards@0.05", "boards@0.10", "boards@0.25",
    ]  # fmt: skip
