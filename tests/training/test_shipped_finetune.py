"""The shipped RL fine-tunes of fig5 and fig5_range: their provenance matches the files,
and they run as ``evaluate --graph proposed=training/data/models/NAME.json`` runs them."""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path

import pytest
import torch

from pgm import load_graph
from training.models import models_dir

ROOT = Path(__file__).resolve().parents[2]
SPEC = models_dir() / "fig5_rl_finetune.json"
PROVENANCE = models_dir() / "fig5_rl_finetune.provenance.json"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def provenance() -> dict:
    return json.loads(PROVENANCE.read_text())


#: the shipped fine-tunes: (name, the GA-fitted model it started from, its updates)
FINE_TUNES = [("fig5_rl_finetune", "fig5", 91), ("fig5_range_rl", "fig5_range", 150)]


@pytest.mark.parametrize(("name", "start", "updates"), FINE_TUNES, ids=[t[0] for t in FINE_TUNES])
def test_provenance_names_the_shipped_files_and_their_digest(name, start, updates):
    provenance = json.loads((models_dir() / f"{name}.provenance.json").read_text())
    spec = models_dir() / f"{name}.json"
    assert provenance["spec"] == f"training/data/models/{name}.json"
    weights = ROOT / provenance["weights"]
    assert weights == spec.with_suffix(".safetensors")
    assert json.loads(spec.read_text())["weights"] == weights.name
    assert _sha256(weights) == provenance["weights_sha256"]
    # the fine-tune started from the GA-fitted model that still ships
    assert provenance["init_weights"] == f"training/data/models/{start}.safetensors"
    assert _sha256(ROOT / provenance["init_weights"]) == provenance["init_weights_sha256"]
    assert _sha256(ROOT / provenance["config"]) == provenance["config_sha256"]


@pytest.mark.parametrize(("name", "start", "updates"), FINE_TUNES, ids=[t[0] for t in FINE_TUNES])
def test_provenance_totals_are_the_run_log(name, start, updates):
    provenance = json.loads((models_dir() / f"{name}.provenance.json").read_text())
    with open(ROOT / provenance["log"], newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == provenance["updates"] == updates
    assert [int(r["update"]) for r in rows] == list(range(1, updates + 1))
    assert sum(int(r["episodes"]) for r in rows) == provenance["episodes"]
    assert sum(int(r["decisions"]) for r in rows) == provenance["decisions"]
    wall = sum(float(r["wall_s"]) for r in rows)
    assert round(wall, 1) == provenance["wall_s_updates"] <= provenance["wall_limit_s"]
    successes = sum(float(r["success_rate"]) * int(r["episodes"]) for r in rows)
    assert round(successes) == provenance["successes_of_samples"]


def test_the_shipped_files_are_the_evaluated_ones(provenance):
    # gaitgraph.protocol's graph digest of the evaluated runs/.../policy.json: its spec
    # bytes (weights entry "policy.safetensors") then the weights' sha256 as text
    settings = json.loads((ROOT / provenance["evaluated"]["settings"]).read_text())
    recorded = settings["settings"]["controller.proposed.graph_sha256"]
    assert recorded == provenance["evaluated"]["graph_sha256"]
    spec = SPEC.read_bytes().replace(b'"fig5_rl_finetune.safetensors"', b'"policy.safetensors"')
    digest = hashlib.sha256(spec)
    digest.update(_sha256(SPEC.with_suffix(".safetensors")).encode())
    assert digest.hexdigest() == recorded


def _parameters(graph) -> dict[str, torch.Tensor]:
    return {
        f"{f.name}/{k}": t
        for f in graph.neural_factors()
        for k, t in f.network.state_dict().items()
    }


def test_the_benchmark_range_fine_tune_is_the_evaluated_variant_and_clips_at_its_range():
    # configs/benchmark.toml's proposed_range_rl runs the shipped file itself: the
    # recorded digest is gaitgraph.protocol's (the spec's bytes, then the weights' sha256)
    spec = models_dir() / "fig5_range_rl.json"
    settings = json.loads((ROOT / "docs/results/benchmark/settings.json").read_text())
    digest = hashlib.sha256(spec.read_bytes())
    digest.update(_sha256(spec.with_suffix(".safetensors")).encode())
    assert settings["settings"]["controller.proposed_range_rl.graph_sha256"] == digest.hexdigest()
    # fine-tuned from fig5_range, so it reads E up to the benchmark's 0.25 m, as that does
    from sim.control import trained_context_range

    assert trained_context_range(spec) == trained_context_range(models_dir() / "fig5_range.json")
    assert trained_context_range(spec)["E"] == (0.0, 0.25)


@pytest.mark.parametrize(("name", "start", "updates"), FINE_TUNES, ids=[t[0] for t in FINE_TUNES])
def test_the_fine_tune_runs_in_the_proposed_controller(name, start, updates):
    from sim.control.controllers import make_controller
    from sim.episodes.rollout import EpisodeConfig, run_episode
    from sim.world.paths import builtin_path

    spec = models_dir() / f"{name}.json"
    tuned = _parameters(load_graph(spec))
    ga = _parameters(load_graph(models_dir() / f"{start}.json"))
    assert sorted(tuned) == sorted(ga)
    assert any(not torch.equal(tuned[k], ga[k]) for k in tuned)  # PPO moved the networks
    options = {"graph_file": str(spec)}  # what evaluate --graph proposed=FILE passes
    used = _parameters(make_controller("proposed", options).graph)
    assert all(torch.equal(used[k], tuned[k]) for k in tuned)
    result = run_episode(
        EpisodeConfig(
            path=builtin_path(1),
            controller="proposed",
            controller_options=options,
            seed=0,
            time_limit_s=4.0,
        )
    )
    assert not (result.failure_reason or "").startswith("controller_error"), result.failure_reason
    assert len(result.replans) >= 3  # replanned at 1 Hz with the fine-tuned graph
    assert result.distance_m > 0.3  # and walked


def _table_rows(text: str, first: str) -> list[list[str]]:
    return [
        [c.strip() for c in line.strip().strip("|").split("|")]
        for line in text.splitlines()
        if line.startswith(f"| {first}")
    ]


def test_the_docs_comparison_is_the_benchmark_records():
    # docs/training.md's RL table copies docs/results/benchmark_rl/{benchmark,comparison}.md
    results = ROOT / "docs" / "results" / "benchmark_rl"
    bench: dict[tuple[str, str, str], list[str]] = {}
    family = ""
    for line in (results / "benchmark.md").read_text().splitlines():
        if line.startswith("## "):
            family = line[3:].strip()
        elif line.startswith("| proposed ("):
            c = [x.strip() for x in line.strip().strip("|").split("|")]
            bench[(family, c[1], c[0][len("proposed (") : -1])] = c
    comparison = (results / "comparison.md").read_text()
    tested = _table_rows(comparison, "GA+RL vs") + _table_rows(comparison, "RL vs")
    tests = {(c[1], c[2], c[0].split(" vs ")[0]): c for c in tested}
    docs = (ROOT / "docs" / "training.md").read_text()
    rows = [r for f in ("flat", "boards", "ramp_along_path") for r in _table_rows(docs, f + " |")]
    assert len(rows) == 11
    for family, level, *success, holm, crosstrack, cot in rows:
        models = ("GA", "GA+RL", "RL")
        assert success == [bench[(family, level, m)][3] for m in models], (family, level)
        assert cot.replace("**", "").split(" / ") == [
            bench[(family, level, m)][5].split(" [")[0] for m in models
        ]
        for model in ("GA+RL", "RL"):
            t = tests[(family, level, model)]
            name = model.replace("+", " + ")
            listed = f"{name} {t[4]} (Holm p {t[6]})"
            assert (listed in holm.split("; ")) == (t[7] == "yes"), (family, level, model)
            listed = f"{name} {t[8]}"
            assert (listed in crosstrack.split("; ")) == (t[9] == "yes"), (family, level, model)
