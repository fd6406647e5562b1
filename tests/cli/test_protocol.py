"""The evaluation protocol (gaitgraph.protocol): every shipped config reads and plans,
a typo in a key is refused naming it, and repeats of a cell differ in seed and terrain."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gaitgraph.errors import UserError
from gaitgraph.protocol import (
    EvaluationSettings,
    plan_episodes,
    read_config,
    result_settings,
    settings_hash,
)
from sim.world.terrain import make_terrain

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs").glob("*.toml"))


def _tables(config: Path) -> dict:
    import tomllib

    return tomllib.loads(config.read_text())


EVALUATE_CONFIGS = [c for c in CONFIGS if "evaluate" in _tables(c)]
RL_CONFIGS = [c for c in CONFIGS if "rl" in _tables(c)]
GA_CONFIGS = [c for c in CONFIGS if "ga" in _tables(c)]


@pytest.mark.parametrize("config", EVALUATE_CONFIGS, ids=[c.name for c in EVALUATE_CONFIGS])
def test_every_shipped_evaluate_config_reads_and_plans(config):
    table = read_config(config)
    settings = EvaluationSettings.from_table(table)
    planned = plan_episodes(settings)
    cells = len(settings.controllers) * len(settings.paths or (1, 2, 3))
    cells *= len(settings.terrains) * max(1, len(settings.conditions))
    assert len(planned) == cells * settings.repeats
    assert len({ep.key for ep in planned}) == len(planned)  # every episode its own key
    assert settings_hash(result_settings(planned))  # the manifest can be written


@pytest.mark.parametrize("config", RL_CONFIGS, ids=[c.name for c in RL_CONFIGS])
def test_every_shipped_rl_config_reads(config):
    from gaitgraph.rl_config import read_rl_config
    from training.rl import RLConfig

    table = read_rl_config(config)  # the CLI's reader: [rl.env] benchmark = FILE expanded
    RLConfig.from_dict(table)  # refuses unknown keys, naming them
    with pytest.raises(ValueError, match="updatez"):
        RLConfig.from_dict({**table, "updatez": 3})


@pytest.mark.parametrize("config", GA_CONFIGS, ids=[c.name for c in GA_CONFIGS])
def test_every_shipped_ga_config_reads(config):
    from gaitgraph.ga_config import ga_settings, read_ga_config
    from training.ga_run import ga_config
    from training.rollouts import family_configs

    for formulation in ("proposed", "legacy"):
        chosen = ga_settings(read_ga_config(config), formulation)
        family_configs(ga_config(formulation, **chosen["config"]).terrains)  # valid fields


def test_every_config_file_is_one_a_reader_checks():
    assert {c.name for c in EVALUATE_CONFIGS} >= {"paper.toml", "quick.toml", "faults.toml"}
    assert set(EVALUATE_CONFIGS) | set(RL_CONFIGS) | set(GA_CONFIGS) == set(CONFIGS)
    assert not set(EVALUATE_CONFIGS) & set(RL_CONFIGS)
    assert not (set(EVALUATE_CONFIGS) | set(RL_CONFIGS)) & set(GA_CONFIGS)


@pytest.mark.parametrize(
    "text, word",
    [
        ("[evaluate]\nrepeat = 2\n", "repeat"),
        ("[evalute]\nrepeats = 2\n", "evalute"),
        ("[evaluate.terrain]\nintensity_per_m = 2.0\n", "intensity_per_m"),
        ('[[evaluate.conditions]]\nname = "x"\ntorque = 0.5\n', "torque"),
        ("[[evaluate.conditions]]\ntorque_scale = 0.5\n", "name"),
        ("[evaluate]\nrepeats = [\n", "not valid TOML"),
    ],
    ids=["key", "table", "terrain-key", "condition-key", "condition-name", "syntax"],
)
def test_a_typo_in_a_config_is_refused_naming_it(tmp_path, text, word):
    file = tmp_path / "typo.toml"
    file.write_text(text)
    with pytest.raises(UserError, match=word):
        read_config(file)


def test_repeats_of_a_cell_get_different_seeds_and_terrains():
    settings = EvaluationSettings(
        controllers=("baseline", "proposed"), paths=("1",), terrains=("nonflat",), repeats=3
    )
    planned = plan_episodes(settings)
    names = ("baseline", "proposed")
    by_controller = {n: [ep.config for ep in planned if ep.key[0] == n] for n in names}
    baseline = by_controller["baseline"]
    assert len({c.seed for c in baseline}) == 3
    obstacles = [make_terrain(c.terrain, c.path).obstacles for c in baseline]
    assert all(len(o) > 10 for o in obstacles)
    for i in range(3):
        for j in range(i + 1, 3):
            assert obstacles[i].shape != obstacles[j].shape or not np.allclose(
                obstacles[i], obstacles[j]
            )
    # the same repeat of another controller meets the same seed and the same obstacles
    for mine, theirs in zip(baseline, by_controller["proposed"], strict=True):
        assert mine.seed == theirs.seed
        np.testing.assert_array_equal(
            make_terrain(mine.terrain, mine.path).obstacles,
            make_terrain(theirs.terrain, theirs.path).obstacles,
        )
    other = plan_episodes(dataclasses.replace(settings, seed=1))
    assert {ep.config.seed for ep in other}.isdisjoint({c.seed for c in baseline})


def test_result_settings_name_what_changes_results_and_not_the_executor():
    base = EvaluationSettings(controllers=("proposed",), paths=("1",), terrains=("flat",))
    settings = result_settings(plan_episodes(base))
    assert settings["episode.time_limit_s"] == 60.0
    assert settings["controller.proposed.backend"] == "beam"
    assert len(settings["controller.proposed.graph_sha256"]) == 64
    same = result_settings(plan_episodes(dataclasses.replace(base, executor="serial")))
    assert settings_hash(same) == settings_hash(settings)
    other = result_settings(plan_episodes(dataclasses.replace(base, replan_period_s=0.5)))
    assert other["episode.replan_period_s"] == 0.5
    assert settings_hash(other) != settings_hash(settings)
