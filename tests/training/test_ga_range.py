"""The GA over the benchmark's range (issue 20 §1; configs/ga_benchmark_range.toml):
its levels and families, training terrain seeds disjoint from every evaluation seed,
E with one meaning (the perceived E of a training terrain at E is E), and a tiny real
run on both families that resumes to the uninterrupted mapping."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import tomllib

from gaitgraph.errors import UserError
from gaitgraph.ga_config import (
    check_seeds_disjoint,
    evaluation_seeds,
    ga_settings,
    read_ga_config,
    training_seeds,
)
from training.ga import Combination, RolloutRequest, family_terrain_seed
from training.ga_run import ga_config, train_mapping
from training.rollouts import RolloutSettings, desired_arc, family_configs, rollout_configs

ROOT = Path(__file__).resolve().parents[2]
RANGE = ROOT / "configs" / "ga_benchmark_range.toml"


def _range_config(formulation: str = "proposed", **overrides):
    chosen = ga_settings(read_ga_config(RANGE), formulation, **overrides)
    return ga_config(formulation, **chosen["config"]), chosen


def test_the_range_config_covers_the_benchmark_levels_on_both_families():
    for formulation in ("proposed", "legacy"):
        config, chosen = _range_config(formulation)
        assert set(config.environments) >= {0.0, 0.025, 0.05, 0.10, 0.15, 0.20, 0.25}
        assert len(config.behaviours) == 5
        assert set(config.terrains) == {"boxes", "boards"}
        assert chosen["out"] == str(
            RANGE.parent / f"../training/data/mapping_range_{formulation}.csv"
        )
    proposed, legacy = _range_config("proposed")[0], _range_config("legacy")[0]
    # the same budget for both formulations
    assert (proposed.population, proposed.generations) == (legacy.population, legacy.generations)
    assert dict(legacy.fixed) == {"d": 2.0}


def test_the_training_families_have_the_benchmarks_parameters():
    from gaitgraph.benchmark import parse_benchmark

    table = tomllib.loads((ROOT / "configs" / "benchmark.toml").read_text())
    families = dict(parse_benchmark(table["evaluate"]["benchmark"]).families)
    training = dict(family_configs(_range_config()[0].terrains))
    assert training["boards"] == families["boards"]
    ramp, boxes = families["ramp_along_path"], training["boxes"]
    assert boxes.kind == "obstacles"  # the ramp's boxes, at one height
    for name in ("intensity_per_m2", "footprint_m", "clear_radius_m", "friction"):
        assert getattr(boxes, name) == getattr(ramp, name), name


def test_training_terrain_seeds_are_disjoint_from_every_evaluation_seed():
    config = _range_config()[0]
    train = training_seeds(config)
    positive = [e for e in config.environments if e > 0]
    assert len(train) == len(positive) * len(config.behaviours) * 2  # all distinct
    assert min(train) >= 2**32
    evaluation = evaluation_seeds()
    origins = " ".join(evaluation.values())
    assert all(f"{name}: terrain seed" in origins for name in ("benchmark.toml", "paper.toml"))
    assert len(evaluation) >= 2 * 1000 and max(evaluation) < 2**32
    assert not train & set(evaluation)
    assert check_seeds_disjoint(config, evaluation) == len(train)
    # the check is real: an evaluation seed that met a training seed is refused, named
    one = sorted(train)[0]
    with pytest.raises(UserError, match=f"{one} is also the repeat 7"):
        check_seeds_disjoint(config, {one: "repeat 7"})


def test_a_training_terrain_at_e_is_perceived_as_e():
    from sim.world.perception import GroundTruthPerception
    from sim.world.terrain import make_terrain

    config, _ = _range_config()
    settings = RolloutSettings(terrains=family_configs(config.terrains))
    for height in (0.05, 0.25):
        for curvature in (0.0, 1.0):
            combination = Combination(height, curvature)
            request = RolloutRequest(combination, {}, seed=123)
            rollouts = rollout_configs(request, settings)
            assert [r.terrain.kind for r in rollouts] == ["obstacles", "boards"]
            arc = desired_arc(curvature)
            for rollout in rollouts:
                terrain = make_terrain(rollout.terrain, rollout.terrain_path)
                assert len(terrain.obstacles) > 0
                assert np.allclose(terrain.obstacles[:, 4], height)
                perception = GroundTruthPerception(terrain.obstacles)
                seen = []
                for i in range(0, len(arc.xy) - 1, 10):  # every 0.5 m along the arc
                    (x0, y0), (x1, y1) = arc.xy[i], arc.xy[i + 1]
                    pose = (float(x0), float(y0), float(np.arctan2(y1 - y0, x1 - x0)))
                    e = perception.estimate(None, -1, pose)
                    if e > 0:
                        seen.append(e)
                assert seen, (rollout.terrain.kind, height, curvature)
                assert np.allclose(seen, height)  # E has the benchmark's meaning: the height


def test_rollouts_per_family_with_their_own_seeds_and_one_on_flat_ground():
    settings = RolloutSettings(terrains=family_configs(_range_config()[0].terrains))
    flat = rollout_configs(RolloutRequest(Combination(0.0, 0.4), {}, seed=9), settings)
    assert len(flat) == 1 and flat[0].terrain_config().kind == "flat"
    two = rollout_configs(RolloutRequest(Combination(0.1, 0.4), {}, seed=9), settings)
    assert [r.terrain.seed for r in two] == [family_terrain_seed(9, 0), family_terrain_seed(9, 1)]
    assert len({r.terrain.seed for r in two}) == 2
    arc = desired_arc(0.4)
    assert np.allclose(arc.xy[0], 0) and np.allclose(np.hypot(*(arc.xy[-1] - [0, 2.5])), 2.5)
    assert np.allclose(np.linalg.norm(np.diff(arc.xy, axis=0), axis=1), 0.05, rtol=1e-4)  # chords


def test_a_range_ga_on_both_families_resumes_to_the_uninterrupted_mapping(tmp_path):
    def config(generations):
        return dataclasses.replace(
            _range_config(population=2, generations=generations, rows_per_combination=2)[0],
            environments=(0.05,),
            behaviours=(0.4,),
        )

    rollout = RolloutSettings(formulation="proposed", duration_s=1.0)
    reference = train_mapping(config(2), rollout, tmp_path / "ref.csv", executor="serial")
    assert reference["rollouts"] % 2 == 0  # every individual on both families
    first = train_mapping(config(1), rollout, tmp_path / "run.csv", executor="serial")
    again = train_mapping(config(2), rollout, tmp_path / "run.csv", resume=True,
                          executor="serial")  # fmt: skip
    assert first["rollouts"] + again["rollouts"] == reference["rollouts"]
    assert (tmp_path / "run.csv").read_text() == (tmp_path / "ref.csv").read_text()
    provenance = json.loads(Path(reference["provenance"]).read_text())
    assert set(provenance["rollout"]["terrains"]) == {"boxes", "boards"}
    assert provenance["config"]["terrains"]["boards"]["kind"] == "boards"
    # a checkpoint of other families is refused on resume, naming them
    other = dataclasses.replace(config(2), terrains={"boxes": config(2).terrains["boxes"]})
    with pytest.raises(ValueError, match="terrains"):
        train_mapping(other, rollout, tmp_path / "run.csv", resume=True, executor="serial")
