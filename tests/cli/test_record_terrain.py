"""The terrain of a committed record, regenerated from its label, seed and settings.json."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitgraph.episode_store import read_manifest, read_records
from gaitgraph.record_terrain import record_obstacles, record_terrain_config
from sim.world.perception import GroundTruthPerception

ROOT = Path(__file__).resolve().parents[2]


def test_regenerated_obstacles_give_the_recorded_ground_truth_E():
    folder = ROOT / "docs" / "results" / "benchmark"
    manifest = read_manifest(folder)
    records = read_records(folder)
    checked = set()
    for rec in records:
        if rec["terrain"] in checked or rec["terrain"] == "flat":
            continue
        checked.add(rec["terrain"])
        obstacles = record_obstacles(rec, manifest)
        assert obstacles is not None and len(obstacles) > 0
        truth = GroundTruthPerception(obstacles)
        traj = np.asarray(rec["trajectory"])
        for replan in rec["replans"]:
            pose = tuple(traj[int(np.argmin(np.abs(traj[:, 0] - replan["t"]))), 1:4])
            assert abs(truth.estimate(None, 0, pose) - replan["E_true"]) < 1e-9, rec["terrain"]
    assert len(checked) == 10  # both families at five levels
    # another episode's seed gives other obstacles; without a manifest nothing is guessed
    rec = next(r for r in records if r["terrain"] == "boards@0.15")
    other = record_obstacles({**rec, "seed": rec["seed"] + 1}, manifest)
    assert not np.array_equal(other, record_obstacles(rec, manifest))
    assert record_terrain_config(rec, None) is None
    assert record_obstacles({**rec, "terrain": "nowhere@0.1"}, manifest) is None
