"""The ``[ga]`` table of a GA config file (``configs/ga_benchmark_range.toml``) and the
command line's overrides of it: the library behind ``gaitgraph train ga --config FILE``
(SPEC §7; the GA itself is :mod:`training.ga_run`).

.. code-block:: toml

    [ga]
    population = 24              # individuals per generation and combination
    generations = 15
    rows_per_combination = 7
    rollout_s = 8.0              # simulated s per individual
    seed = 0
    environments = [0.0, 0.05]   # E (m)
    behaviours = [0.0, 0.4]      # B (1/m)
    executor = "process"         # serial | process | ray
    workers = 2
    ray_address = "HOST:PORT"
    out = "../training/data/mapping_range_{cpg}.csv"   # relative to this file
    [ga.terrains.boards]         # terrain families (sim.world.terrain.TerrainConfig
    kind = "boards"              # fields but the height, which is E, and the seed)

Unknown keys are refused, naming them. With ``terrains`` the training terrains' seeds
are checked disjoint from every evaluation seed of the shipped configs
(:func:`check_seeds_disjoint`).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from gaitgraph.errors import UserError
from gaitgraph.toml_file import read_table

__all__ = [
    "GA_KEYS",
    "check_seeds_disjoint",
    "evaluation_seeds",
    "ga_settings",
    "read_ga_config",
    "training_seeds",
]

#: keys of the ``[ga]`` table
GA_KEYS = (
    "population", "generations", "rows_per_combination", "rollout_s", "seed",
    "environments", "behaviours", "executor", "workers", "ray_address", "out", "terrains",
)  # fmt: skip
#: repeats per cell every evaluation seed set covers, beyond a config's own ``repeats``
EVALUATION_REPEATS = 1000
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def read_ga_config(path: str | Path | None) -> dict[str, Any]:
    """The validated ``[ga]`` table of ``path`` ({} for None); ``out`` made relative to the
    file's folder. UserError names an unknown table or key, or a TOML syntax error."""
    if path is None:
        return {}
    file = Path(path)
    table = read_table(file, "ga")
    bad = sorted(set(table) - set(GA_KEYS))
    if bad:
        raise UserError(
            f"--config {file}: unknown [ga] key {bad[0]!r}; known: {', '.join(GA_KEYS)}"
        )
    terrains = table.get("terrains", {})
    if not isinstance(terrains, dict) or not all(isinstance(t, dict) for t in terrains.values()):
        raise UserError(f"--config {file}: [ga.terrains]: expected one table per terrain family")
    if "out" in table:
        table["out"] = str(file.parent / str(table["out"]))
    return table


def ga_settings(table: dict[str, Any], formulation: str, **overrides: Any) -> dict[str, Any]:
    """The GA's settings: ``table`` (:func:`read_ga_config`) with ``overrides`` (the
    command line; None = not given) winning, and the defaults of ``train ga`` for the rest.
    Returns the keyword arguments of :func:`training.ga_run.ga_config` under ``config``
    and the run's (``rollout_s``, ``executor``, ``workers``, ``ray_address``, ``out``)."""
    defaults = {"population": 24, "generations": 15, "rows_per_combination": 7,
                "rollout_s": 8.0, "seed": 0, "executor": "process"}  # fmt: skip
    values = {**defaults, **table}
    values.update({k: v for k, v in overrides.items() if v is not None})
    for name in ("population", "generations", "rows_per_combination", "seed"):
        if isinstance(values[name], bool) or not isinstance(values[name], int):
            raise UserError(f"[ga] {name}: expected an integer, got {values[name]!r}")
    for name in ("environments", "behaviours"):
        if name in values and values[name] is not None:
            values[name] = _numbers(name, values[name])
    if "out" in values and values["out"] is not None:
        values["out"] = str(values["out"]).replace("{cpg}", formulation)
    config = {k: values.get(k) for k in ("population", "generations", "rows_per_combination",
                                         "seed", "environments", "behaviours")}  # fmt: skip
    config["terrains"] = values.get("terrains") or {}
    run = {k: values.get(k) for k in ("rollout_s", "executor", "workers", "ray_address", "out")}
    return {"config": config, **run}


def _numbers(name: str, value: Any) -> tuple[float, ...]:
    items = value if isinstance(value, (list, tuple)) else [value]
    try:
        numbers = tuple(float(v) for v in items)
    except (TypeError, ValueError):
        raise UserError(f"[ga] {name}: expected a list of numbers, got {value!r}") from None
    if not numbers:
        raise UserError(f"[ga] {name}: expected at least one number")
    return numbers


def training_seeds(config) -> set[int]:
    """Every terrain seed a GA run with terrain families uses (``training.ga.GAConfig``):
    one per combination with E > 0 and family (:func:`training.ga.family_terrain_seed`)."""
    from training.ga import family_terrain_seed

    seeds = set()
    for i, combination in enumerate(config.combinations):
        if combination.environment_m > 0:
            for k in range(len(config.terrains)):
                seeds.add(family_terrain_seed(config.terrain_seed(i), k))
    return seeds


def evaluation_seeds(configs: Iterable[Path] | None = None) -> dict[int, str]:
    """seed -> where it comes from, for every episode and terrain seed the evaluate configs
    (default: every shipped ``configs/*.toml`` with an ``[evaluate]`` table) plan, over at
    least :data:`EVALUATION_REPEATS` repeats of each (so more ``--repeats`` are covered)."""
    from gaitgraph.protocol import episode_seed, read_config, terrain_seed

    files = sorted(CONFIGS.glob("*.toml")) if configs is None else list(configs)
    out: dict[int, str] = {}
    for file in files:
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10
            import tomli as tomllib
        if "evaluate" not in tomllib.loads(Path(file).read_text(encoding="utf-8")):
            continue
        table = read_config(file)
        seed = int(table.get("seed", 0))
        repeats = max(int(table.get("repeats", 1)), EVALUATION_REPEATS)
        for r in range(repeats):
            episode = episode_seed(seed, r)
            for value, what in ((episode, "episode"), (terrain_seed(episode), "terrain")):
                origin = f"{Path(file).name}: {what} seed of repeat {r}"
                out[value] = f"{out[value]}; {origin}" if value in out else origin
    return out


def check_seeds_disjoint(config, evaluation: dict[int, str] | None = None) -> int:
    """Refuse (UserError) a GA run whose training terrain seeds meet an evaluation seed
    (``evaluation``: seed -> origin, default :func:`evaluation_seeds` of the shipped
    configs); returns how many training seeds were checked. Training seeds are >= 2**32
    and evaluation seeds 32-bit, so they cannot meet; this checks it."""
    train = training_seeds(config)
    evaluation = evaluation_seeds() if evaluation is None else evaluation
    shared = sorted(train & set(evaluation))
    if shared:
        raise UserError(
            f"[ga] seed {config.seed}: training terrain seed {shared[0]} is also the "
            f"{evaluation[shared[0]]}; choose another seed"
        )
    low = [s for s in train if s < 2**32]
    if low:
        raise UserError(f"[ga]: training terrain seed {low[0]} is 32-bit, as evaluation seeds are")
    return len(train)
