"""A whole GA run, from settings to the mapping CSV with its provenance: the library
behind ``gaitgraph train ga`` (SPEC §7).

:func:`ga_config` builds the :class:`training.ga.GAConfig` of a CPG formulation (SPEC §3
domains; the legacy formulation fixes d = 2), :func:`train_mapping` runs it in the
simulator (:class:`training.rollouts.SimEvaluator` on a runner's executor), checkpointing
after every generation (``resume=True`` continues; see :mod:`training.ga`), and writes
the mapping CSV, ``<name>.provenance.json`` beside it (the GA and rollout settings, the
simulator's, the executor, this run's wall time, rollouts and simulated seconds, the
best fitness per generation) and optionally the convergence plot.

Interrupts: a ``KeyboardInterrupt`` stops the rollout workers at once and propagates;
every finished generation is in the checkpoint, and no mapping is written. Turning
SIGINT/SIGTERM into it, and the exit codes, are the command's (``gaitgraph.interrupts``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from training.ga import (
    TRAINING_BEHAVIOURS,
    TRAINING_ENVIRONMENTS,
    GAConfig,
    checkpoint_path,
    run_ga,
)
from training.rollouts import RolloutSettings, SimEvaluator, family_configs

__all__ = ["ga_config", "ga_files", "train_mapping"]


def ga_config(
    formulation: str,
    population: int = 24,
    generations: int = 15,
    rows_per_combination: int = 7,
    seed: int = 0,
    environments: Sequence[float] | None = None,
    behaviours: Sequence[float] | None = None,
    terrains: dict[str, dict[str, Any]] | None = None,
) -> GAConfig:
    """The GA settings of ``formulation`` (``proposed`` or ``legacy``) over every parameter's
    SPEC §3 domain (:data:`cpg.DEFAULT_DOMAINS`); ``environments`` E (m) and ``behaviours``
    B (1/m) default to the paper's §IV values. ``legacy`` fixes d = 2. ``terrains``: the
    terrain families each individual is scored on (``GAConfig.terrains``; default the
    paper's Poisson boxes)."""
    from cpg import DEFAULT_DOMAINS

    return GAConfig(
        formulation=formulation,
        domains={k: tuple(v) for k, v in DEFAULT_DOMAINS.items()},
        population=population,
        generations=generations,
        rows_per_combination=rows_per_combination,
        seed=seed,
        environments=tuple(environments) if environments else TRAINING_ENVIRONMENTS,
        behaviours=tuple(behaviours) if behaviours else TRAINING_BEHAVIOURS,
        fixed={"d": 2.0} if formulation == "legacy" else {},
        terrains=dict(terrains or {}),
    )


def ga_files(
    formulation: str,
    out: str | Path | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
) -> tuple[Path, Path]:
    """The mapping CSV and the checkpoint a run writes: ``out`` (default
    ``training/data/mapping_<formulation>.csv``) and ``checkpoint`` (default beside it,
    ``<name>.checkpoint.json``). Without ``resume`` the checkpoint must not exist yet
    (ValueError: the run it belongs to would be overwritten)."""
    from training.mapping import mapping_path

    out = Path(out) if out else mapping_path(formulation)
    checkpoint = Path(checkpoint) if checkpoint else checkpoint_path(out)
    if checkpoint.exists() and not resume:
        raise ValueError(
            f"--checkpoint {checkpoint} already exists: add --resume to continue that run, or "
            "give another --checkpoint (or --out)"
        )
    return out, checkpoint


def train_mapping(
    config: GAConfig,
    rollout: RolloutSettings,
    out: str | Path | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    executor: str = "process",
    workers: int | None = None,
    ray_address: str | None = None,
    curves: str | Path | None = None,
    on_generation: Callable[[int, dict[str, float]], None] | None = None,
) -> dict[str, Any]:
    """Run the GA ``config`` with rollouts ``rollout`` and write its mapping.

    ``out``, ``checkpoint``: the mapping CSV and the checkpoint (defaults, and the
    refusal to overwrite a checkpoint without ``resume``: :func:`ga_files`).
    ``executor``/``workers``/``ray_address``: where rollouts run
    (:class:`sim.episodes.runner.Runner`). ``curves``: also plot the best fitness per generation
    to this PNG. ``on_generation(generation, best fitness per combination)`` after each.

    Returns mapping, provenance, checkpoint (paths), rows, wall_s (this run's wall time,
    s) and rollouts (simulated in this run; a resume replays the rest from the checkpoint).
    """
    from sim.world.client import SimSettings
    from training.mapping import mapping_rows, write_mapping
    from training.plots import plot_convergence

    out, checkpoint = ga_files(config.formulation, out, checkpoint, resume)
    if config.terrains:  # the families every individual is scored on (checkpointed)
        rollout = replace(rollout, terrains=family_configs(config.terrains))
    started = time.perf_counter()
    # an interrupt (any exception) stops the workers without waiting for rollouts in flight
    with SimEvaluator(rollout, executor, workers, ray_address) as evaluator:
        result = run_ga(config, evaluator, checkpoint, resume, on_generation)
    wall = time.perf_counter() - started
    rows = mapping_rows(result)
    provenance = {
        "command": "gaitgraph train ga",
        "config": config.to_json(),
        "rollout": {
            "duration_s": rollout.duration_s,
            "formulation": rollout.formulation,
            "fitness_weights": rollout.weights.__dict__,
            "terrains": {name: asdict(t) for name, t in rollout.terrains} or "poisson boxes",
            "terrain_seeds": "training.ga.family_terrain_seed (>= 2**32)"
            if rollout.terrains
            else "derived_seed(combination seed, 1)",
        },
        "sim": SimSettings().__dict__,
        "executor": executor,
        "wall_s_this_run": wall,
        "rollouts_this_run": evaluator.rollouts,
        "sim_seconds_this_run": evaluator.sim_seconds,
        "resumed": resume,
        "best_per_generation": result.best_per_generation,
    }
    csv_path, prov_path = write_mapping(rows, out, provenance)
    if curves:
        plot_convergence(
            result.best_per_generation,
            curves,
            title=f"GA best fitness per generation ({config.formulation} CPG)",
        )
    return {
        "mapping": str(csv_path),
        "provenance": str(prov_path),
        "rows": len(rows),
        "wall_s": wall,
        "rollouts": evaluator.rollouts,
        "checkpoint": str(checkpoint),
    }
