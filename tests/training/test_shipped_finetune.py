"""The shipped RL fine-tune of fig5: its provenance matches the files, and it runs as
``evaluate --graph proposed=training/data/models/fig5_rl_finetune.json`` runs it."""

from __future__ import annotations

import csv
import hashlib
import json
from pathlib import Path

import pytest
import torch

from pgm import load_graph
from training.models import models_dir, pretrained_path

ROOT = Path(__file__).resolve().parents[2]
SPEC = models_dir() / "fig5_rl_finetune.json"
PROVENANCE = models_dir() / "fig5_rl_finetune.provenance.json"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def provenance() -> dict:
    return json.loads(PROVENANCE.read_text())


def test_provenance_names_the_shipped_files_and_their_digest(provenance):
    assert provenance["spec"] == "training/data/models/fig5_rl_finetune.json"
    weights = ROOT / provenance["weights"]
    assert weights == SPEC.with_suffix(".safetensors")
    assert json.loads(SPEC.read_text())["weights"] == weights.name
    assert _sha256(weights) == provenance["weights_sha256"]
    # the fine-tune started from the GA-fitted model that still ships
    assert _sha256(ROOT / provenance["init_weights"]) == provenance["init_weights_sha256"]
    assert _sha256(ROOT / provenance["config"]) == provenance["config_sha256"]


def test_provenance_totals_are_the_run_log(provenance):
    with open(ROOT / provenance["log"], newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == provenance["updates"] == 91
    assert [int(r["update"]) for r in rows] == list(range(1, 92))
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


def test_the_fine_tune_runs_in_the_proposed_controller():
    from sim.control.controllers import make_controller
    from sim.episodes.rollout import EpisodeConfig, run_episode
    from sim.world.paths import builtin_path

    tuned = _parameters(load_graph(SPEC))
    ga = _parameters(load_graph(pretrained_path("fig5")))
    assert sorted(tuned) == sorted(ga)
    assert any(not torch.equal(tuned[k], ga[k]) for k in tuned)  # PPO moved the networks
    options = {"graph_file": str(SPEC)}  # what evaluate --graph proposed=FILE passes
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
