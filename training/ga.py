"""Genetic algorithm that finds good CPG parameters for every (environment, behaviour) pair.

One pymoo mixed-variable GA per combination (E, B), all run in lock step: each
generation asks every GA for its new individuals, evaluates them together in one batch
(through the simulator's runner, so ``--executor ray`` spreads a generation over a
cluster), and tells the fitness back.

Checkpoint and resume
---------------------
The only expensive thing is a rollout, and a rollout's outcome depends only on the
combination, the parameters and the seed. So the checkpoint is the archive of every
evaluated individual with its outcome (JSON, written atomically after each
generation), and resuming *replays* the GAs from their seeds, answering from the archive
instead of the simulator until the archive runs out. The replayed GAs pass through
exactly the states of the interrupted run, so a resumed run ends where an uninterrupted
one with the same seed ends, and an interrupt loses at most the generation in flight.
Nothing is pickled.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from training.atomic import write_atomic

__all__ = [
    "TRAINING_ENVIRONMENTS",
    "TRAINING_BEHAVIOURS",
    "Combination",
    "GAConfig",
    "RolloutRequest",
    "RolloutOutcome",
    "GAResult",
    "Evaluator",
    "checkpoint_path",
    "family_terrain_seed",
    "run_ga",
]

#: Average obstacle heights E (m) of the paper's §IV.
TRAINING_ENVIRONMENTS: tuple[float, ...] = (0.0, 0.01, 0.025, 0.035, 0.05, 0.1)
#: Desired curvatures B (1/m) of the paper's §IV.
TRAINING_BEHAVIOURS: tuple[float, ...] = (0.0, 0.2, 0.286, 0.4, 1.0)

CHECKPOINT_VERSION = 1


@dataclass(frozen=True)
class Combination:
    """One (E, B) training condition: obstacle height (m) and desired curvature (1/m)."""

    environment_m: float
    curvature_per_m: float

    @property
    def key(self) -> str:
        return f"E={self.environment_m:g},B={self.curvature_per_m:g}"


@dataclass(frozen=True)
class GAConfig:
    """Settings of one GA run (one CPG formulation, every combination).

    =====================  ==========================================================
    formulation            ``"proposed"`` or ``"legacy"`` (legacy fixes d = 2)
    population             individuals per generation and combination
    generations            generations (the initial population is generation 0)
    rows_per_combination   best distinct individuals of each combination kept
    seed                   seeds the GAs and the terrains
    environments           E values (m)
    behaviours             B values (1/m)
    domains                name → allowed values of every parameter (SPEC §3)
    fixed                  name → value of parameters that are not searched
    terrains               family name → ``sim.world.terrain.TerrainConfig`` fields
                           (plain data; the height is E): every individual is scored
                           on each family, fitness = their mean. Empty (default) =
                           the paper's Poisson boxes (``training.rollouts``)
    =====================  ==========================================================
    """

    formulation: str
    domains: Mapping[str, tuple[float, ...]]
    population: int = 24
    generations: int = 15
    rows_per_combination: int = 7
    seed: int = 0
    environments: tuple[float, ...] = TRAINING_ENVIRONMENTS
    behaviours: tuple[float, ...] = TRAINING_BEHAVIOURS
    fixed: Mapping[str, float] = field(default_factory=dict)
    terrains: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.population < 2:
            raise ValueError(f"population: expected an integer >= 2, got {self.population}")
        if self.generations < 1:
            raise ValueError(f"generations: expected an integer >= 1, got {self.generations}")
        if self.rows_per_combination < 1:
            raise ValueError(
                f"rows_per_combination: expected an integer >= 1, got {self.rows_per_combination}"
            )
        for name, values in self.domains.items():
            if len(values) == 0:
                raise ValueError(f"domains.{name}: expected at least one value")
        for name in self.fixed:
            if name not in self.domains:
                raise ValueError(
                    f"fixed: {name!r} is not a parameter (known: {list(self.domains)})"
                )
        if not self.environments or not self.behaviours:
            raise ValueError("environments/behaviours: expected at least one value each")
        for name, fields_ in self.terrains.items():
            if not name or not isinstance(fields_, Mapping):
                raise ValueError(f"terrains.{name}: expected a table of TerrainConfig fields")

    @property
    def searched(self) -> tuple[str, ...]:
        return tuple(n for n in self.domains if n not in self.fixed)

    @property
    def combinations(self) -> tuple[Combination, ...]:
        return tuple(Combination(e, b) for e in self.environments for b in self.behaviours)

    def terrain_seed(self, index: int) -> int:
        """Seed of combination ``index``'s terrain: every individual there sees the same one."""
        return int(np.random.SeedSequence([self.seed, index]).generate_state(1)[0])

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["domains"] = {k: list(v) for k, v in self.domains.items()}
        d["fixed"] = dict(self.fixed)
        d["environments"] = list(self.environments)
        d["behaviours"] = list(self.behaviours)
        d["terrains"] = {k: {f: _plain(v) for f, v in t.items()} for k, t in self.terrains.items()}
        if not self.terrains:  # the paper's range: its shipped checkpoints stay readable
            d.pop("terrains")
        return d


def family_terrain_seed(combination_seed: int, family: int) -> int:
    """Seed of terrain family ``family``'s obstacles (``GAConfig.terrains``, in order)
    under the combination whose seed is ``combination_seed`` (``GAConfig.terrain_seed``):
    64-bit and >= 2**32, so never one of the evaluation's seeds, which are 32-bit by
    construction (``gaitgraph.protocol.episode_seed``/``terrain_seed``; the property is
    checked by ``gaitgraph.ga_config.check_seeds_disjoint``)."""
    state = np.random.SeedSequence([int(combination_seed), int(family), 2]).generate_state(
        1, np.uint64
    )
    return int(state[0]) | (1 << 32)


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (list, tuple)) else value


@dataclass(frozen=True)
class RolloutRequest:
    """One rollout to evaluate: parameters (name → value) under a combination."""

    combination: Combination
    params: Mapping[str, float]
    seed: int


@dataclass(frozen=True)
class RolloutOutcome:
    """What a rollout scored; ``failure_reason`` is set when it ended early."""

    fitness: float
    base_score: float = 0.0
    self_contact: bool = False
    chassis_contact_fraction: float = 0.0
    failure_reason: str | None = None


Evaluator = Callable[[Sequence[RolloutRequest]], list[RolloutOutcome]]


@dataclass
class GAResult:
    """Per combination: best fitness per generation, and the archive of evaluations."""

    config: GAConfig
    best_per_generation: dict[str, list[float]]
    archive: dict[str, dict[str, dict[str, Any]]]  # combination key → genome key → outcome
    generations_done: int

    def top_individuals(self, combination: Combination) -> list[tuple[dict[str, float], dict]]:
        """The best distinct individuals of a combination, best first (ties by genome)."""
        entries = self.archive.get(combination.key, {})
        ranked = sorted(entries.items(), key=lambda kv: (-kv[1]["fitness"], kv[0]))
        out = []
        for genome_key, outcome in ranked[: self.config.rows_per_combination]:
            out.append((_decode(genome_key, self.config), outcome))
        return out


def _genome_key(values: Mapping[str, Any], config: GAConfig) -> str:
    """Stable text key of an individual: the domain index of every searched parameter."""
    return ",".join(str(int(values[n])) for n in config.searched)


def _decode(genome_key: str, config: GAConfig) -> dict[str, float]:
    idx = [int(i) for i in genome_key.split(",")] if genome_key else []
    params = {n: float(config.domains[n][i]) for n, i in zip(config.searched, idx, strict=True)}
    params.update({n: float(v) for n, v in config.fixed.items()})
    return {n: params[n] for n in config.domains}


def _make_algorithm(config: GAConfig, index: int):
    from pymoo.core.mixed import MixedVariableGA
    from pymoo.core.problem import Problem
    from pymoo.core.variable import Choice

    variables = {n: Choice(options=list(range(len(config.domains[n])))) for n in config.searched}
    problem = Problem(vars=variables, n_obj=1)
    algorithm = MixedVariableGA(pop_size=config.population)
    seed = int(np.random.SeedSequence([config.seed, index, 1]).generate_state(1)[0] % (2**31))
    algorithm.setup(problem, seed=seed, verbose=False)
    return algorithm


def checkpoint_path(mapping_csv: str | Path) -> Path:
    """The checkpoint beside a mapping: ``mapping_<cpg>.csv`` -> ``mapping_<cpg>.checkpoint.json``
    (the shipped mappings' checkpoints are their provenance, in ``training/data/``)."""
    mapping_csv = Path(mapping_csv)
    return mapping_csv.with_name(f"{mapping_csv.stem}.checkpoint.json")


def _load_checkpoint(path: Path, config: GAConfig) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not a readable GA checkpoint ({exc})") from None
    if data.get("version") != CHECKPOINT_VERSION:
        raise ValueError(f"{path}: checkpoint version {data.get('version')!r}, expected 1")
    saved = data.get("config", {})
    current = json.loads(json.dumps(config.to_json()))
    for name, value in current.items():
        if name == "generations":
            continue  # a resumed run may go on for more generations
        if saved.get(name) != value:
            raise ValueError(
                f"{path}: checkpoint was made with {name}={saved.get(name)!r}, "
                f"this run has {name}={value!r}"
            )
    return data


def run_ga(
    config: GAConfig,
    evaluate: Evaluator,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    on_generation: Callable[[int, dict[str, float]], None] | None = None,
) -> GAResult:
    """Run (or resume) the GA of every combination for ``config.generations`` generations.

    Parameters
    ----------
    config : GAConfig
    evaluate : callable
        Scores a batch of :class:`RolloutRequest` (one generation of every combination).
    checkpoint : path, optional
        JSON file rewritten atomically after every generation.
    resume : bool
        Continue from ``checkpoint`` (its settings must match ``config``).
    on_generation : callable, optional
        Called after each generation with its number and the best fitness per combination.
    """
    ckpt_path = Path(checkpoint) if checkpoint is not None else None
    archive: dict[str, dict[str, dict[str, Any]]] = {c.key: {} for c in config.combinations}
    if resume:
        if ckpt_path is None or not ckpt_path.exists():
            raise FileNotFoundError(f"resume: no checkpoint at {ckpt_path}")
        saved = _load_checkpoint(ckpt_path, config)
        for key, entries in saved.get("archive", {}).items():
            archive.setdefault(key, {}).update(entries)

    combos = config.combinations
    algorithms = [_make_algorithm(config, i) for i in range(len(combos))]
    best: dict[str, list[float]] = {c.key: [] for c in combos}

    for generation in range(config.generations):
        populations = [alg.ask() for alg in algorithms]
        requests: list[RolloutRequest] = []
        pending: list[tuple[int, str]] = []
        for i, (combo, pop) in enumerate(zip(combos, populations, strict=True)):
            for x in pop.get("X"):
                key = _genome_key(x, config)
                if key not in archive[combo.key] and (i, key) not in pending:
                    pending.append((i, key))
                    requests.append(
                        RolloutRequest(combo, _decode(key, config), config.terrain_seed(i))
                    )
        if requests:
            outcomes = evaluate(requests)
            if len(outcomes) != len(requests):
                raise RuntimeError(
                    f"evaluator returned {len(outcomes)} outcomes for {len(requests)}"
                )
            for (i, key), outcome in zip(pending, outcomes, strict=True):
                fitness = outcome.fitness if math.isfinite(outcome.fitness) else -1e9
                archive[combos[i].key][key] = {**asdict(outcome), "fitness": fitness}
        for i, (combo, pop) in enumerate(zip(combos, populations, strict=True)):
            fitness = [archive[combo.key][_genome_key(x, config)]["fitness"] for x in pop.get("X")]
            pop.set("F", -np.asarray(fitness, dtype=float).reshape(-1, 1))
            algorithms[i].tell(infills=pop)
            best[combo.key].append(float(-algorithms[i].opt.get("F")[0, 0]))
        if ckpt_path is not None and requests:
            write_atomic(
                ckpt_path,
                json.dumps(
                    {
                        "version": CHECKPOINT_VERSION,
                        "config": config.to_json(),
                        "generation": generation,
                        "archive": archive,
                    }
                ),
            )
        if on_generation is not None:
            on_generation(generation, {k: v[-1] for k, v in best.items()})

    return GAResult(config, best, archive, config.generations)
