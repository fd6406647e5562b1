"""Score GA individuals by simulating them: :class:`training.ga.RolloutRequest` →
:class:`sim.episodes.rollout.RolloutConfig` → the sim runner (the same
`sim.episodes.scene.World.run` loop as every episode) → Eq. 7 fitness.

Rollout protocol (one individual under one (E, B))
=================  =======  ====================================================
duration_s         8.0      simulated time with the parameters held fixed
terrain            E > 0:   Poisson boxes of height E around the start (seeded per
                            combination, so every individual of a combination
                            walks over the same boxes); E = 0: flat
start              origin, facing +x, CPG on its limit cycle at the gait's phases
fitness            Eq. 7 line integral for c = B along the base path in the start
                   frame, × 0.75 on leg–leg contact, × (1 − chassis-contact fraction)
failure            a rollout that tips over or diverges keeps the path it walked
                   until then (so it scores what it achieved, usually little)
=================  =======  ====================================================
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from training.fitness import FitnessWeights, penalised_fitness
from training.ga import RolloutOutcome, RolloutRequest

__all__ = ["RolloutSettings", "SimEvaluator", "rollout_config", "outcome_of"]


@dataclass(frozen=True)
class RolloutSettings:
    """How each GA individual is simulated (see the module table)."""

    formulation: str = "proposed"
    duration_s: float = 8.0
    weights: FitnessWeights = FitnessWeights()

    def __post_init__(self) -> None:
        if not self.duration_s > 0:
            raise ValueError(f"duration_s: expected > 0 s, got {self.duration_s}")


def rollout_config(request: RolloutRequest, settings: RolloutSettings):
    from sim.episodes.rollout import RolloutConfig

    return RolloutConfig(
        params=dict(request.params),
        formulation=settings.formulation,
        obstacle_height_m=request.combination.environment_m,
        duration_s=settings.duration_s,
        seed=request.seed,
    )


def outcome_of(result, request: RolloutRequest, settings: RolloutSettings) -> RolloutOutcome:
    from training.field import line_integral, robot_to_field

    xy = result.trajectory[:, 1:3] if len(result.trajectory) else None
    base = (
        0.0
        if xy is None
        else line_integral(robot_to_field(xy), request.combination.curvature_per_m)
    )
    fitness = penalised_fitness(
        base, result.self_contact, result.chassis_contact_fraction, settings.weights
    )
    return RolloutOutcome(
        fitness=fitness,
        base_score=base,
        self_contact=result.self_contact,
        chassis_contact_fraction=result.chassis_contact_fraction,
        failure_reason=result.failure_reason,
    )


class SimEvaluator:
    """A GA evaluator backed by the simulator's runner (a context manager).

    ``executor`` is one of the runner's (``serial``, ``process``, ``ray``); the pool is
    kept between generations. ``progress(done, total)`` is called as rollouts finish.
    """

    def __init__(
        self,
        settings: RolloutSettings,
        executor: str = "process",
        workers: int | None = None,
        ray_address: str | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        from sim.episodes.runner import Runner

        self.settings = settings
        self.progress = progress
        self.runner = Runner(executor, workers, ray_address)
        self.rollouts = 0
        self.sim_seconds = 0.0

    def __enter__(self) -> SimEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.runner.__exit__(*exc)  # on an error or an interrupt the workers stop at once

    def __call__(self, requests: Sequence[RolloutRequest]) -> list[RolloutOutcome]:
        configs = [rollout_config(r, self.settings) for r in requests]
        results = self.runner.map(configs, self.progress)
        self.rollouts += len(results)
        self.sim_seconds += sum(float(r.timings.get("sim_s", 0.0)) for r in results)
        return [outcome_of(res, req, self.settings) for res, req in zip(results, requests)]
