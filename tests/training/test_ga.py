"""The GA engine: determinism, checkpoints and exact resume (with a cheap objective).

The simulator-backed evaluator is tested in test_rollouts.py; here the objective is a
closed-form function of the parameters so that many generations run in milliseconds.
"""

from __future__ import annotations

import json

import pytest

from training.ga import GAConfig, RolloutOutcome, run_ga
from training.mapping import MAPPING_COLUMNS, mapping_rows, read_mapping, write_mapping

DOMAINS = {
    "d": (2.0, 8.0),
    **{f"k{i}": (0.0, 1.0, 2.0, 3.0) for i in range(2, 7)},
    "a1": (0.05, 0.1, 0.15),
    "a2": (0.05, 0.1, 0.15),
    "b": (0.1, 0.2),
    "h": (0.12, 0.2),
}


def _config(**kw):
    base = dict(
        formulation="proposed",
        domains=DOMAINS,
        population=6,
        generations=5,
        rows_per_combination=3,
        environments=(0.0, 0.1),
        behaviours=(0.0, 0.4),
        seed=3,
    )
    base.update(kw)
    return GAConfig(**base)


class CountingObjective:
    """Fitness from the parameters alone; counts the rollouts it was asked for."""

    def __init__(self, fail_at_call: int | None = None):
        self.calls = 0
        self.rollouts = 0
        self.fail_at_call = fail_at_call

    def __call__(self, requests):
        self.calls += 1
        if self.fail_at_call is not None and self.calls == self.fail_at_call:
            raise KeyboardInterrupt
        self.rollouts += len(requests)
        return [
            RolloutOutcome(
                fitness=r.params["a1"]
                + r.params["a2"]
                + r.combination.curvature_per_m * r.params["d"]
                - 0.01 * abs(r.params["k2"] - 2.0)
                + r.combination.environment_m * r.params["h"]
            )
            for r in requests
        ]


def test_same_seed_same_result():
    a = run_ga(_config(), CountingObjective())
    b = run_ga(_config(), CountingObjective())
    assert a.best_per_generation == b.best_per_generation
    assert a.archive == b.archive


def test_best_fitness_never_decreases_and_improves():
    r = run_ga(_config(generations=8), CountingObjective())
    for curve in r.best_per_generation.values():
        assert all(b >= a for a, b in zip(curve, curve[1:]))
    assert any(curve[-1] > curve[0] for curve in r.best_per_generation.values())


def test_resume_after_interrupt_matches_uninterrupted_run(tmp_path):
    full = run_ga(_config(), CountingObjective())
    ckpt = tmp_path / "ga.json"
    interrupted = CountingObjective(fail_at_call=4)  # dies while evaluating generation 3
    with pytest.raises(KeyboardInterrupt):
        run_ga(_config(), interrupted, checkpoint=ckpt)
    saved = json.loads(ckpt.read_text())
    assert saved["generation"] == 2  # generations 0..2 were kept
    resumed_objective = CountingObjective()
    resumed = run_ga(_config(), resumed_objective, checkpoint=ckpt, resume=True)
    assert resumed.best_per_generation == full.best_per_generation
    assert resumed.archive == full.archive
    # only the lost generation and the later ones were evaluated again
    assert resumed_objective.rollouts + interrupted.rollouts == sum(
        len(v) for v in full.archive.values()
    )


def test_resume_rejects_a_checkpoint_of_other_settings(tmp_path):
    ckpt = tmp_path / "ga.json"
    run_ga(_config(generations=1), CountingObjective(), checkpoint=ckpt)
    with pytest.raises(ValueError, match="population"):
        run_ga(_config(population=8), CountingObjective(), checkpoint=ckpt, resume=True)


def test_resume_rejects_a_corrupted_checkpoint(tmp_path):
    ckpt = tmp_path / "ga.json"
    ckpt.write_text('{"version": 1, "arch')
    with pytest.raises(ValueError, match="checkpoint"):
        run_ga(_config(), CountingObjective(), checkpoint=ckpt, resume=True)


def test_fixed_parameters_are_not_searched():
    cfg = _config(formulation="legacy", fixed={"d": 2.0})
    r = run_ga(cfg, CountingObjective())
    rows = mapping_rows(r)
    assert {row["d"] for row in rows} == {2.0}


@pytest.mark.parametrize(
    "field, kw",
    [
        ("population", {"population": 1}),
        ("generations", {"generations": 0}),
        ("fixed", {"fixed": {"zz": 1.0}}),
    ],
    ids=["population", "generations", "fixed"],
)
def test_bad_config_names_the_field(field, kw):
    with pytest.raises(ValueError, match=field):
        _config(**kw)


def test_mapping_csv_round_trip(tmp_path):
    r = run_ga(_config(), CountingObjective())
    rows = mapping_rows(r)
    assert len(rows) == 4 * 3
    path, prov = write_mapping(
        rows, tmp_path / "mapping_proposed.csv", {"config": r.config.to_json()}
    )
    assert path.read_text().splitlines()[0] == ",".join(MAPPING_COLUMNS)
    back = read_mapping(path)
    assert len(back) == len(rows)
    for a, b in zip(rows, back):
        for k in MAPPING_COLUMNS[1:]:
            assert b[k] == pytest.approx(a[k])
    assert json.loads(prov.read_text())["rows"] == len(rows)


def test_read_mapping_names_the_bad_line(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text(",".join(MAPPING_COLUMNS) + "\nproposed,0,0,2,0,0,0,0,0,0.1,x,0.1,0.2,1,0\n")
    with pytest.raises(ValueError, match=r"m\.csv:2: a2"):
        read_mapping(p)
