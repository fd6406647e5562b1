"""The GA on the real simulator: a tiny configuration, interrupted and resumed."""

from __future__ import annotations

import pytest

from cpg import DEFAULT_DOMAINS
from training.ga import Combination, GAConfig, RolloutRequest, run_ga
from training.rollouts import RolloutSettings, SimEvaluator

SETTINGS = RolloutSettings(formulation="proposed", duration_s=1.5)


def _tiny(**kw) -> GAConfig:
    base = dict(
        formulation="proposed",
        domains={k: tuple(v) for k, v in DEFAULT_DOMAINS.items()},
        population=3,
        generations=3,
        rows_per_combination=2,
        environments=(0.05,),
        behaviours=(0.4,),
        seed=11,
    )
    base.update(kw)
    return GAConfig(**base)


class Interrupting:
    """Passes requests to a real evaluator and raises on the n-th batch (a Ctrl-C)."""

    def __init__(self, inner, at_call: int):
        self.inner, self.at_call, self.calls = inner, at_call, 0

    def __call__(self, requests):
        self.calls += 1
        if self.calls == self.at_call:
            raise KeyboardInterrupt
        return self.inner(requests)


def test_resumed_ga_on_the_simulator_matches_the_uninterrupted_run(tmp_path):
    with SimEvaluator(SETTINGS, executor="serial") as evaluator:
        full = run_ga(_tiny(), evaluator)
        ckpt = tmp_path / "ga.json"
        with pytest.raises(KeyboardInterrupt):
            run_ga(_tiny(), Interrupting(evaluator, at_call=3), checkpoint=ckpt)
        resumed = run_ga(_tiny(), evaluator, checkpoint=ckpt, resume=True)
    assert resumed.archive == full.archive
    assert resumed.best_per_generation == full.best_per_generation


def test_walking_forward_scores_more_than_standing_still_on_a_straight_line():
    combo = Combination(0.0, 0.0)
    walk = dict(
        d=2.0,
        k2=3.14159265,
        k3=0.0,
        k4=3.14159265,
        k5=0.0,
        k6=3.14159265,
        a1=0.1,
        a2=0.1,
        b=0.1,
        h=0.2,
    )
    tiny_steps = {**walk, "a1": 0.05, "a2": 0.05}
    with SimEvaluator(SETTINGS, executor="serial") as evaluator:
        far, short = evaluator(
            [RolloutRequest(combo, walk, 1), RolloutRequest(combo, tiny_steps, 1)]
        )
    assert far.failure_reason is None
    assert far.fitness > short.fitness > 0.0
