"""A whole GA run as a library (training.ga_run) on the real simulator: tiny settings
(one combination, 2 individuals, 1 s rollouts), interrupted, resumed, documented."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from training.ga_run import ga_config, ga_files, train_mapping
from training.rollouts import RolloutSettings

DOCS = Path(__file__).resolve().parents[2] / "docs"
ROLLOUT = RolloutSettings(formulation="proposed", duration_s=1.0)


def _config(generations: int = 2):
    return ga_config("proposed", population=2, generations=generations,
                     rows_per_combination=2, seed=5, environments=(0.0,),
                     behaviours=(0.4,))  # fmt: skip


def test_ga_config_fixes_d_for_legacy_and_defaults_to_the_papers_combinations():
    from training.ga import TRAINING_BEHAVIOURS, TRAINING_ENVIRONMENTS

    legacy = ga_config("legacy")
    assert dict(legacy.fixed) == {"d": 2.0} and "d" not in legacy.searched
    assert legacy.environments == TRAINING_ENVIRONMENTS
    assert legacy.behaviours == TRAINING_BEHAVIOURS
    assert ga_config("proposed", environments=(0.01,)).environments == (0.01,)
    assert not ga_config("proposed").fixed


def test_ga_files_defaults_beside_the_mapping_and_refuses_to_overwrite(tmp_path):
    out, checkpoint = ga_files("proposed", tmp_path / "m.csv")
    assert checkpoint == tmp_path / "m.checkpoint.json"
    checkpoint.write_text("{}")
    with pytest.raises(ValueError, match="--checkpoint .* already exists"):
        ga_files("proposed", out)
    assert ga_files("proposed", out, resume=True) == (out, checkpoint)


def test_an_interrupted_ga_keeps_its_checkpoint_and_resumes_to_the_same_mapping(
    tmp_path, children_left
):
    reference = train_mapping(_config(), ROLLOUT, tmp_path / "ref" / "m.csv", executor="serial")
    assert reference["rows"] == 2 and reference["rollouts"] >= 2
    provenance = json.loads(Path(reference["provenance"]).read_text())
    assert provenance["config"]["population"] == 2 and provenance["resumed"] is False
    assert len(provenance["best_per_generation"]["E=0,B=0.4"]) == 2

    out = tmp_path / "run" / "m.csv"

    def interrupt_after_generation_0(generation: int, best: dict) -> None:
        raise KeyboardInterrupt  # as Ctrl-C once generation 0 is checkpointed

    with pytest.raises(KeyboardInterrupt):
        train_mapping(_config(), ROLLOUT, out, executor="process", workers=2,
                      on_generation=interrupt_after_generation_0)  # fmt: skip
    assert not children_left(), "rollout workers outlived the interrupt"
    assert not out.exists()  # no mapping from a half-run GA
    checkpoint = out.with_name("m.checkpoint.json")
    saved = json.loads(checkpoint.read_text())
    assert saved["generation"] == 0
    replayed = len(saved["archive"]["E=0,B=0.4"])  # the rollouts of generation 0
    resumed = train_mapping(_config(), ROLLOUT, out, resume=True, executor="serial")
    assert out.read_text() == Path(reference["mapping"]).read_text()
    assert resumed["rollouts"] == reference["rollouts"] - replayed  # not simulated again
    assert json.loads(Path(resumed["provenance"]).read_text())["resumed"] is True


def test_the_python_block_of_docs_training_runs(tmp_path, monkeypatch, run_doc_blocks):
    monkeypatch.chdir(tmp_path)
    namespace = run_doc_blocks(DOCS / "training.md")
    assert (tmp_path / "runs/tiny_mapping.csv").is_file()
    assert Path(namespace["summary"]["checkpoint"]).is_file()
