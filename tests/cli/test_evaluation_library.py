"""The evaluation as a library (gaitgraph.evaluation, gaitgraph.single_episode): called
from Python, on the real simulator, with tiny protocols (a 1 m path, 3 s episodes)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from gaitgraph.errors import UserError
from gaitgraph.evaluation import (
    EvaluationRun,
    read_results,
    run_evaluation,
    write_results,
)
from gaitgraph.protocol import EvaluationSettings

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _settings(path_file: Path, **changes) -> EvaluationSettings:
    base = EvaluationSettings(
        controllers=("baseline",), path_file=str(path_file), terrains=("flat", "nonflat"),
        repeats=2, seed=3, executor="serial", time_limit_s=3.0,
    )  # fmt: skip
    return dataclasses.replace(base, **changes)


def _records(out: Path) -> list[dict]:
    """The folder's records without their wall timings, sorted by key."""
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    for r in records:
        r.pop("timings", None)
    return sorted(records, key=lambda r: (r["terrain"], r["seed"]))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of the tiny protocol (4 episodes), through the library."""
    root = tmp_path_factory.mktemp("evaluation")
    path_file = root / "short.csv"
    path_file.write_text("x,y\n0,0\n0.5,0.02\n1.0,0.08\n")
    out = root / "reference"
    result = run_evaluation(_settings(path_file), out)
    return path_file, out, result


def test_run_evaluation_returns_what_it_wrote(reference):
    _, out, result = reference
    assert result.episodes == 4 and result.failed == 0 and result.out == out
    assert [(c["terrain"], c["episodes"]) for c in result.cells] == [("flat", 2), ("nonflat", 2)]
    # each cell's rate is its episodes' successes recomputed from the raw records
    records = _records(out)
    for cell in result.cells:
        mine = [r for r in records if r["terrain"] == cell["terrain"]]
        assert cell["success_rate"] == sum(r["success"] for r in mine) / len(mine)
    assert json.loads((out / "cells.json").read_text()) == json.loads(json.dumps(result.summary()))
    assert (out / "table1.md").is_file() and (out / "paths_flat.png").is_file()
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 4


def test_an_interrupted_run_keeps_its_episodes_stops_its_workers_and_resumes(
    reference, tmp_path, children_left
):
    path_file, ref_out, _ = reference
    out = tmp_path / "run"

    def interrupt_after_one(done: int, total: int) -> None:
        if done == 1:
            raise KeyboardInterrupt  # as Ctrl-C in the caller's program

    settings = _settings(path_file, executor="process", workers=2)
    with pytest.raises(KeyboardInterrupt):
        with EvaluationRun.open(settings, out) as evaluation:
            evaluation.run(progress=interrupt_after_one)
    assert evaluation.saved >= 1 and len(evaluation.planned) == 4
    assert not children_left(), "workers outlived the interrupted run"
    saved = len((out / "episodes.jsonl").read_text().splitlines())
    assert 1 <= saved < 4
    resumed = run_evaluation(_settings(path_file), out, resume=True)
    assert resumed.episodes == 4
    assert _records(out) == _records(ref_out)
    assert (out / "table1.md").read_text() == (ref_out / "table1.md").read_text()


def test_resume_refuses_other_settings_and_a_fresh_run_refuses_a_used_folder(reference, tmp_path):
    import shutil

    path_file, ref_out, _ = reference
    out = tmp_path / "copy"
    shutil.copytree(ref_out, out)
    with pytest.raises(UserError, match="episode.time_limit_s"):
        EvaluationRun.open(_settings(path_file, time_limit_s=4.0), out, resume=True)
    with pytest.raises(UserError, match="--resume"):
        EvaluationRun.open(_settings(path_file), out)
    with EvaluationRun.open(_settings(path_file, repeats=1), out, resume=True) as evaluation:
        assert evaluation.todo == [] and evaluation.saved == 4  # fewer repeats: all held


def test_read_results_drops_a_torn_line_and_write_results_rebuilds(reference, tmp_path):
    import shutil

    _, ref_out, result = reference
    out = tmp_path / "torn"
    shutil.copytree(ref_out, out)
    lines = (out / "episodes.jsonl").read_text().splitlines(keepends=True)
    (out / "episodes.jsonl").write_text("".join(lines[:3]) + lines[3][:40])
    records, torn = read_results(out)
    assert torn and len(records) == 3
    summary = write_results(records, out)
    assert sum(c["episodes"] for c in summary["cells"]) == 3
    assert json.loads((out / "cells.json").read_text())["cells"] == summary["cells"]
    (out / "episodes.jsonl").write_text("")
    with pytest.raises(UserError, match="holds no episodes"):
        read_results(out)


def test_plot_result_paths_and_render_planned_episode(reference, tmp_path):
    from gaitgraph.episode_store import read_records
    from gaitgraph.single_episode import plot_result_paths, render_planned_episode
    from sim.episodes.render import RenderSettings

    path_file, ref_out, _ = reference
    records = read_records(ref_out)
    summary = plot_result_paths(records, tmp_path / "p.png", terrain="flat")
    assert summary["episodes"] == 2 and summary["path"] == "short"
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(UserError, match="one path at a time"):
        plot_result_paths(records, tmp_path / "q.png", paths=["1", "2"])
    settings = _settings(path_file, terrains=("flat",), repeats=1, time_limit_s=1.0)
    out = render_planned_episode(settings, tmp_path / "e.gif", RenderSettings(64, 48, 4.0))
    assert out["sim_s"] == pytest.approx(1.0, abs=0.05)
    assert (tmp_path / "e.gif").read_bytes()[:3] == b"GIF"
    with pytest.raises(UserError, match="expected one"):
        render_planned_episode(_settings(path_file), tmp_path / "f.gif")


def test_the_python_blocks_of_docs_evaluation_run(tmp_path, monkeypatch, run_doc_blocks):
    monkeypatch.chdir(tmp_path)
    namespace = run_doc_blocks(DOCS / "evaluation.md")
    assert namespace["more"].episodes == 4
    assert len((tmp_path / "results/tiny/episodes.jsonl").read_text().splitlines()) == 4


def test_plot_result_paths_of_many_episodes_keeps_its_layout(tmp_path):
    # 60 episodes: one legend entry each would fill the figure (matplotlib warns, an error here)
    from gaitgraph.episode_store import read_records
    from gaitgraph.single_episode import plot_result_paths

    records = read_records(Path(__file__).resolve().parents[2] / "docs" / "results" / "paper")
    summary = plot_result_paths(records, tmp_path / "many.png", paths=["1"], terrain="flat")
    assert summary["episodes"] == 60
    assert (tmp_path / "many.png").read_bytes()[:4] == b"\x89PNG"


def test_plot_result_paths_draws_the_obstacles_and_marks_the_failures(tmp_path):
    from gaitgraph.episode_store import read_manifest, read_records
    from gaitgraph.single_episode import plot_result_paths

    folder = Path(__file__).resolve().parents[2] / "docs" / "results" / "paper"
    records = [r for r in read_records(folder) if r["controller"] == "kent2021"]
    summary = plot_result_paths(records, tmp_path / "k.png", paths=["3"], terrain="nonflat",
                                manifest=read_manifest(folder))  # fmt: skip
    cell = [r for r in records if r["path"] == "3" and r["terrain"] == "nonflat"]
    assert summary["failed"] == sum(not r["success"] for r in cell) > 0
    assert summary["obstacles_drawn"]
    bare = plot_result_paths(records, tmp_path / "b.png", paths=["3"], terrain="nonflat")
    assert not bare["obstacles_drawn"]  # without the run's settings nothing is guessed
