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

With terrain families (``RolloutSettings.terrains``, from ``GAConfig.terrains``: the
benchmark's range, docs/training.md) each individual is rolled out once per family, each
family's terrain at height E (``obstacles``: Poisson boxes of height E around the start;
``boards``: boards of height E laid across the desired arc of curvature B from the start,
:func:`desired_arc`), seeded by ``training.ga.family_terrain_seed`` (>= 2**32); its fitness is the
mean of the families' (self-contact if any had it, the chassis fraction their mean). At
E = 0 every family is flat ground: one rollout stands for all.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from training.fitness import FitnessWeights, penalised_fitness
from training.ga import RolloutOutcome, RolloutRequest, family_terrain_seed

__all__ = [
    "ARC_LENGTH_M",
    "RolloutSettings",
    "SimEvaluator",
    "combined_outcome",
    "desired_arc",
    "family_configs",
    "outcome_of",
    "rollout_config",
    "rollout_configs",
]

#: length of the desired arc that boards are laid across (m): an 8 s rollout at the
#: fastest gaits' ≈ 0.6 m/s covers < 5 m
ARC_LENGTH_M = 6.0
#: obstacles lower than this are not built (sim.world.terrain): such an E is flat ground
_FLAT_BELOW_M = 0.002


@dataclass(frozen=True)
class RolloutSettings:
    """How each GA individual is simulated (see the module table). ``terrains``: the
    families every individual is scored on, (name, ``sim.world.terrain.TerrainConfig``)
    pairs (:func:`family_configs`); empty = the paper's Poisson boxes."""

    formulation: str = "proposed"
    duration_s: float = 8.0
    weights: FitnessWeights = FitnessWeights()
    terrains: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if not self.duration_s > 0:
            raise ValueError(f"duration_s: expected > 0 s, got {self.duration_s}")


def family_configs(terrains: Mapping[str, Mapping[str, Any]]) -> tuple[tuple[str, Any], ...]:
    """``GAConfig.terrains`` (plain tables) as (name, TerrainConfig) pairs; a bad field
    raises ValueError naming the family."""
    from sim.world.terrain import TerrainConfig

    out = []
    for name, table in terrains.items():
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in table.items()}
        if "obstacle_height_m" in values or "seed" in values:
            raise ValueError(f"terrains.{name}: the height is E and the seed the GA's; drop them")
        try:
            out.append((str(name), TerrainConfig(**values)))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"terrains.{name}: {exc}") from None
    return tuple(out)


def desired_arc(curvature_per_m: float, length_m: float = ARC_LENGTH_M):
    """The desired path of a rollout in its start frame: from the origin along +x, turning
    left with curvature B (1/m; SPEC §3, training.field), as a ``sim.world.paths.Path``
    with points every 5 cm."""
    import numpy as np

    from sim.world.paths import Path

    s = np.linspace(0.0, length_m, int(round(length_m / 0.05)) + 1)
    c = float(curvature_per_m)
    if c < 1e-9:
        xy = np.column_stack([s, np.zeros_like(s)])
    else:
        xy = np.column_stack([np.sin(c * s) / c, (1.0 - np.cos(c * s)) / c])
    return Path(name=f"arc_B{c:g}", xy=xy)


def rollout_config(request: RolloutRequest, settings: RolloutSettings):
    """The one rollout of ``request`` on the paper's terrain (no families)."""
    from sim.episodes.rollout import RolloutConfig

    return RolloutConfig(
        params=dict(request.params),
        formulation=settings.formulation,
        obstacle_height_m=request.combination.environment_m,
        duration_s=settings.duration_s,
        seed=request.seed,
    )


def rollout_configs(request: RolloutRequest, settings: RolloutSettings) -> list:
    """The rollouts that score ``request``: one per terrain family (one in all at E = 0,
    or without families)."""
    from sim.episodes.rollout import RolloutConfig

    height = request.combination.environment_m
    if not settings.terrains:
        return [rollout_config(request, settings)]
    if height < _FLAT_BELOW_M:
        return [replace(rollout_config(request, settings), obstacle_height_m=0.0)]
    path = desired_arc(request.combination.curvature_per_m)
    configs = []
    for k, (_name, base) in enumerate(settings.terrains):
        seed = family_terrain_seed(request.seed, k)
        terrain = replace(base, obstacle_height_m=height, seed=seed)
        configs.append(
            RolloutConfig(
                params=dict(request.params),
                formulation=settings.formulation,
                obstacle_height_m=height,
                duration_s=settings.duration_s,
                seed=request.seed,
                terrain=terrain,
                terrain_path=path,
            )
        )
    return configs


def combined_outcome(outcomes: Sequence[RolloutOutcome]) -> RolloutOutcome:
    """One individual's outcome over its families: mean fitness, base score and chassis
    fraction; self-contact if any; the first failure."""
    if len(outcomes) == 1:
        return outcomes[0]
    n = len(outcomes)
    fitness = [o.fitness if math.isfinite(o.fitness) else -1e9 for o in outcomes]
    return RolloutOutcome(
        fitness=sum(fitness) / n,
        base_score=sum(o.base_score for o in outcomes) / n,
        self_contact=any(o.self_contact for o in outcomes),
        chassis_contact_fraction=sum(o.chassis_contact_fraction for o in outcomes) / n,
        failure_reason=next((o.failure_reason for o in outcomes if o.failure_reason), None),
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
        per_request = [rollout_configs(r, self.settings) for r in requests]
        configs = [c for group in per_request for c in group]
        results = iter(self.runner.map(configs, self.progress))
        self.rollouts += len(configs)
        outcomes = []
        for request, group in zip(requests, per_request):
            scored = []
            for _ in group:
                result = next(results)
                self.sim_seconds += float(result.timings.get("sim_s", 0.0))
                scored.append(outcome_of(result, request, self.settings))
            outcomes.append(combined_outcome(scored))
        return outcomes
