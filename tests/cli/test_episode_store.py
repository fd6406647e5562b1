"""The results folder of an evaluation (gaitgraph.episode_store): torn lines, damage,
refusal of other settings, plan order. No simulation: records are plain dicts."""

from __future__ import annotations

import json

import pytest

from gaitgraph.episode_store import EpisodeStore, order_records, read_episodes
from gaitgraph.errors import UserError

SETTINGS = {"episode.time_limit_s": 4.0, "controller.proposed.top_k": 4}


def _record(controller: str, seed: int, condition: str | None = None) -> dict:
    rec = {"controller": controller, "path": "1", "terrain": "flat", "seed": seed, "success": True}
    if condition is not None:
        rec["condition"] = condition
    return rec


def _key(controller: str, seed: int, condition: str = "none") -> tuple:
    return (controller, "1", "flat", condition, seed)


PLAN = [_key("baseline", 1), _key("baseline", 2), _key("proposed", 1), _key("proposed", 2)]


def test_appended_records_are_whole_lines_and_a_torn_tail_is_dropped(tmp_path):
    with EpisodeStore.open(tmp_path, SETTINGS, PLAN, resume=False) as store:
        store.append(_record("baseline", 1))
        store.append(_record("proposed", 2))
    file = tmp_path / "episodes.jsonl"
    whole = file.read_bytes()
    assert whole.count(b"\n") == 2 and whole.endswith(b"\n")
    file.write_bytes(whole + b'{"controller": "prop')  # a crash mid-write
    records, intact = read_episodes(file)
    assert [r["seed"] for r in records] == [1, 2] and intact == len(whole)
    with EpisodeStore.open(tmp_path, SETTINGS, PLAN, resume=True) as store:
        assert file.read_bytes() == whole  # the torn tail is cut off before appending
        assert store.has(_key("proposed", 2)) and not store.has(_key("proposed", 1))
        store.append(_record("proposed", 1))
    assert [json.loads(line)["seed"] for line in file.read_text().splitlines()] == [1, 2, 1]


def test_a_damaged_line_before_the_end_is_refused_naming_it(tmp_path):
    file = tmp_path / "episodes.jsonl"
    file.write_text(json.dumps(_record("baseline", 1)) + "\nnot json\n" + "{}\n")
    with pytest.raises(UserError, match="line 2"):
        read_episodes(file)


def test_resume_refuses_other_settings_naming_the_first_that_differs(tmp_path):
    EpisodeStore.open(tmp_path, SETTINGS, PLAN, resume=False).close()
    changed = {**SETTINGS, "episode.time_limit_s": 60.0}
    with pytest.raises(UserError, match=r"episode\.time_limit_s is 4\.0 there and 60\.0"):
        EpisodeStore.open(tmp_path, changed, PLAN, resume=True)
    with pytest.raises(UserError, match="--resume"):
        EpisodeStore.open(tmp_path, SETTINGS, PLAN, resume=False)


def test_a_controller_only_one_run_has_is_a_change_of_plan_not_of_settings(tmp_path):
    baseline_only = {"episode.time_limit_s": 4.0, "controller.baseline": "baseline"}
    EpisodeStore.open(tmp_path, baseline_only, PLAN[:2], resume=False).close()
    both = {**baseline_only, "controller.proposed": "proposed", "controller.proposed.top_k": 4}
    EpisodeStore.open(tmp_path, both, PLAN, resume=True).close()  # adds proposed: fine
    other = {**both, "controller.baseline.gain": 2.0}
    with pytest.raises(UserError, match="controller.baseline.gain"):
        EpisodeStore.open(tmp_path, other, PLAN, resume=True)


def test_records_are_reported_in_plan_order_whatever_order_they_finished_in():
    finished = [_record("proposed", 2), _record("baseline", 2), _record("other", 9),
                _record("baseline", 1)]  # fmt: skip
    ordered = order_records(finished, PLAN)
    assert [(r["controller"], r["seed"]) for r in ordered] == [
        ("baseline", 1), ("baseline", 2), ("proposed", 2), ("other", 9),
    ]  # fmt: skip


def test_an_episode_that_raised_is_noted_apart_and_stays_missing(tmp_path):
    with EpisodeStore.open(tmp_path, SETTINGS, PLAN, resume=False) as store:
        store.append_error(_key("proposed", 1), "RuntimeError: boom")
    (entry,) = [json.loads(x) for x in (tmp_path / "errors.jsonl").read_text().splitlines()]
    assert entry == {"controller": "proposed", "path": "1", "terrain": "flat",
                     "condition": "none", "seed": 1, "error": "RuntimeError: boom"}  # fmt: skip
    with EpisodeStore.open(tmp_path, SETTINGS, PLAN, resume=True) as store:
        assert not store.has(_key("proposed", 1))  # --resume runs it again


def test_read_records_reads_a_committed_compressed_folder_and_names_a_missing_one(tmp_path):
    from pathlib import Path

    from gaitgraph.episode_store import read_records

    folder = Path(__file__).resolve().parents[2] / "docs" / "results" / "paper"
    assert not (folder / "episodes.jsonl").exists()  # committed results hold only the .gz
    records = read_records(folder)
    assert len(records) == 360 and records == read_records(folder / "episodes.jsonl.gz")
    (tmp_path / "episodes.jsonl").write_text('{"a": 1}\n{"a": 2}\n{"a"')  # torn last line
    assert read_records(tmp_path) == [{"a": 1}, {"a": 2}]
    with pytest.raises(UserError, match="no episodes.jsonl"):
        read_records(tmp_path / "empty")


def test_a_plan_grown_by_terrain_cells_with_dots_in_their_labels_resumes():
    """``boards@0.10`` holds a dot: the items of a plan are found by their markers, not by
    splitting names (a benchmark run on some levels resumed with all of them was refused)."""
    from gaitgraph.episode_store import _first_difference

    def terrain(label: str, height: float) -> dict:
        return {f"terrain.{label}.kind": "boards", f"terrain.{label}.height_m": height}

    saved = {"episode.time_limit_s": 60.0, "controller.baseline": "baseline",
             **terrain("boards@0.05", 0.05), **terrain("boards@0.20", 0.2)}  # fmt: skip
    grown = {**saved, **terrain("boards@0.10", 0.1), "controller.proposed": "proposed",
             "controller.proposed.top_k": 4}  # fmt: skip
    assert _first_difference(saved, grown) is None
    changed = {**grown, "terrain.boards@0.05.height_m": 0.06}
    assert "terrain.boards@0.05.height_m" in _first_difference(saved, changed)
    assert "episode.time_limit_s" in _first_difference(
        saved, {**grown, "episode.time_limit_s": 30.0}
    )
