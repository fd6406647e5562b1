"""The evaluation protocol (SPEC §8): which episodes an evaluation runs, the settings that
change their results, and the per-cell summary. The CLI (``gaitgraph evaluate``,
``render``, ``demo``) and the benchmarks call this module; it holds no click code.

An evaluation is controllers × paths × terrains × fault conditions × repeats. Repeat r of
every cell uses the episode seed ``SeedSequence([seed, r])`` and the terrain seed
:func:`terrain_seed` of it, so all controllers meet the same obstacles and start offsets
in a repeat, and the repeats of a cell differ in both.

A config file is TOML with one ``[evaluate]`` table (:data:`EVALUATE_KEYS`); unknown
tables and keys are refused, naming them, so a typo cannot silently fall back to a
default:

.. code-block:: toml

    [evaluate]
    controllers = ["baseline"]
    paths = [1, 2, 3]            # or path_file = "my_path.csv"
    terrains = ["flat", "nonflat"]
    repeats = 20
    seed = 0
    backend = "beam"
    executor = "process"         # serial | process | ray
    time_limit_s = 60.0
    replan_period_s = 1.0
    perception = "ground_truth"  # or "depth_camera"
    [evaluate.terrain]           # the non-flat terrain (sim.world.terrain.TerrainConfig fields)
    intensity_per_m2 = 2.0
    [evaluate.controller_options.proposed]   # options of one controller
    top_k = 8                    # (sim.control.inference_controllers.InferenceController)
    [evaluate.variants.proposed_no_sp]       # a named variant of a controller (VARIANT_KEYS):
    controller = "proposed"      # listed in `controllers` by its name; its records carry
    options = { filter = false } # the name, paired with the others by path, terrain, seed
    perception = "ground_truth"  # (optional) its own perception
    graph = "training/data/models/fig5_legacy.json"  # (optional) its graph
    [[evaluate.conditions]]      # fault conditions (CONDITION_KEYS); none = no faults
    name = "weak actuators"
    torque_scale = 0.6
    [evaluate.benchmark]         # the difficulty benchmark (gaitgraph.benchmark): its
    levels_m = [0.05, 0.10]      # terrain cells replace flat/nonflat; --terrains picks
    [evaluate.benchmark.families.boards]     # cells by label (flat, boards@0.10, ...)
    kind = "boards"
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from gaitgraph.errors import UserError

__all__ = [
    "CONDITION_KEYS",
    "EVALUATE_KEYS",
    "TERRAINS",
    "VARIANT_KEYS",
    "EvaluationSettings",
    "PlannedEpisode",
    "default_controllers",
    "episode_key",
    "episode_seed",
    "inference_options",
    "load_paths",
    "plan_episodes",
    "read_config",
    "result_settings",
    "settings_hash",
    "summarize_cells",
    "terrain_seed",
]

TERRAINS = ("flat", "nonflat")
#: top-level tables a config file may hold
CONFIG_TABLES = ("evaluate", "ablation")
#: keys of the ``[evaluate]`` table
EVALUATE_KEYS = (
    "controllers", "paths", "path_file", "terrains", "repeats", "seed", "backend",
    "executor", "ray_address", "workers", "time_limit_s", "replan_period_s", "perception",
    "lookahead_m", "control_period_steps", "goal_tolerance_m", "terrain", "graphs", "conditions",
    "controller_options", "benchmark", "variants",
)  # fmt: skip
#: where :func:`read_config` puts the file's top-level ``[ablation]`` table in the table it
#: returns (not a key a user writes inside ``[evaluate]``)
ABLATION_TABLE = "__ablation__"
#: keys of a ``[evaluate.variants.NAME]`` table
VARIANT_KEYS = ("controller", "options", "perception", "graph")
#: fault-condition keys (``[[evaluate.conditions]]``) -> what they change in an episode
CONDITION_KEYS = {
    "perception_noise_m": "std of the noise on E (m)",
    "depth_noise_m": "std of the depth camera's per-pixel noise (m)",
    "encoder_drift_rad_s": "joint offsets growing at this rate (rad/s)",
    "torque_scale": "factor on every torque limit (weakened actuators)",
    "control_latency_s": "delay from observation to new parameters (s)",
}
#: controllers that take no inference backend or graph
_NO_BACKEND = ("baseline", "fixed")
#: inference controller -> the shipped trained graph it uses by default (training.models)
_CONTROLLER_GRAPHS = {"proposed": "fig5", "kent2021": "kent2021"}
#: EpisodeConfig fields that differ per episode (they are in the key, not the settings)
_PER_EPISODE_FIELDS = ("path", "controller", "controller_options", "seed", "terrain",
                       "terrain_label")  # fmt: skip


@dataclass(frozen=True)
class EvaluationSettings:
    """Everything an evaluation is run with (the ``[evaluate]`` keys, see the module help).

    ``controllers`` None = every controller whose model exists (:func:`default_controllers`);
    ``paths`` None = the built-in paths 1, 2, 3 (or ``path_file``). Mappings are read-only.
    """

    controllers: tuple[str, ...] | None = None
    paths: tuple[str, ...] | None = None
    path_file: str | None = None
    terrains: tuple[str, ...] = TERRAINS
    repeats: int = 1
    seed: int = 0
    backend: str = "beam"
    executor: str = "process"
    ray_address: str | None = None
    workers: int | None = None
    time_limit_s: float = 60.0
    replan_period_s: float = 1.0
    perception: str = "ground_truth"
    lookahead_m: float | None = None
    control_period_steps: int = 1
    goal_tolerance_m: float = 0.3  # the primary success rule (SPEC §6.12)
    terrain: Mapping[str, Any] = field(default_factory=dict)
    graphs: Mapping[str, str] = field(default_factory=dict)
    controller_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    conditions: tuple[Mapping[str, Any], ...] = ()
    benchmark: Mapping[str, Any] | None = None  # the [evaluate.benchmark] table
    variants: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    # the config's [ablation] comparisons (gaitgraph.ablation_config); they choose what
    # the report compares, not what an episode does, so they are not result settings
    ablation: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        if self.paths is not None and self.path_file is not None:
            raise UserError("use either --paths or --path-file, not both")
        if self.ray_address and self.executor != "ray":
            raise UserError("--ray-address needs --executor ray")
        try:
            repeats = int(self.repeats)
        except (TypeError, ValueError):
            repeats = 0
        if repeats < 1:
            raise UserError(f"--repeats: expected an integer >= 1, got {self.repeats!r}")
        if not isinstance(self.controller_options, Mapping) or not all(
            isinstance(v, Mapping) for v in self.controller_options.values()
        ):
            raise UserError("[evaluate.controller_options]: expected one table per controller")
        if not isinstance(self.terrain, Mapping):
            raise UserError("[evaluate.terrain]: expected a table of TerrainConfig fields")
        _check_variants(self.variants)

    @classmethod
    def from_table(cls, table: Mapping[str, Any], **overrides: Any) -> EvaluationSettings:
        """Settings from a config's ``[evaluate]`` table; ``overrides`` (the command line,
        None = not given) win. ``graphs`` and ``controller_options`` are merged."""
        values: dict[str, Any] = {}
        for name in ("controllers", "paths", "terrains"):
            if name in table:
                values[name] = _as_list(table[name])
        for name in ("path_file", "repeats", "seed", "backend", "executor", "ray_address",
                     "workers", "time_limit_s", "replan_period_s", "perception",
                     "lookahead_m", "control_period_steps", "goal_tolerance_m"):  # fmt: skip
            if name in table:
                values[name] = table[name]
        values["terrain"] = dict(table.get("terrain", {}))
        values["graphs"] = dict(table.get("graphs", {}))
        options = table.get("controller_options", {})
        if not isinstance(options, Mapping) or not all(
            isinstance(v, Mapping) for v in options.values()
        ):
            raise UserError("[evaluate.controller_options]: expected one table per controller")
        values["controller_options"] = {k: dict(v) for k, v in options.items()}
        values["conditions"] = tuple(table.get("conditions", ()))
        if "benchmark" in table:
            values["benchmark"] = table["benchmark"]
        if "variants" in table:
            values["variants"] = {k: dict(v) for k, v in dict(table["variants"]).items()}
        if ABLATION_TABLE in table:
            from gaitgraph.ablation_config import parse_ablation

            values["ablation"] = parse_ablation(table[ABLATION_TABLE])
        for name, value in overrides.items():
            if value is None:
                continue
            if name == "graphs":
                values["graphs"] = {**values["graphs"], **value}
            elif name == "controller_options":
                merged = values["controller_options"]
                for controller, opts in value.items():
                    merged.setdefault(controller, {}).update(opts)
            else:
                values[name] = value
        if values.get("benchmark") is not None and values.get("terrains") is None:
            from gaitgraph.benchmark import parse_benchmark, terrain_cells

            cells = terrain_cells(parse_benchmark(values["benchmark"]))
            values["terrains"] = [c.label for c in cells]  # every cell of the benchmark
        if overrides.get("path_file") is not None and overrides.get("paths") is None:
            values.pop("paths", None)  # --path-file replaces the config's paths
        if overrides.get("paths") is not None and overrides.get("path_file") is None:
            values.pop("path_file", None)
        for name in ("controllers", "paths", "terrains"):
            if values.get(name) is not None:
                values[name] = tuple(values[name])
        return cls(**values)


@dataclass(frozen=True)
class PlannedEpisode:
    """One episode of an evaluation: its key, its config and its fault condition's name."""

    key: tuple[str, str, str, str, int]  # controller, path, terrain, condition, seed
    config: Any  # sim.episodes.rollout.EpisodeConfig
    condition: str


def read_config(file: str | FilePath | None) -> dict[str, Any]:
    """The validated ``[evaluate]`` table of a TOML config file ({} for None).

    Raises :class:`UserError` naming an unknown table or key, or a TOML syntax error.
    """
    if file is None:
        return {}
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    with open(file, "rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise UserError(f"--config {file}: not valid TOML: {exc}") from exc
    unknown = sorted(set(data) - set(CONFIG_TABLES))
    if unknown:
        raise UserError(
            f"--config {file}: unknown table or key {unknown[0]!r}; known: {list(CONFIG_TABLES)}"
        )
    table = data.get("evaluate", {})
    if not isinstance(table, dict):
        raise UserError(f"--config {file}: [evaluate] must be a table")
    unknown = sorted(set(table) - set(EVALUATE_KEYS))
    if unknown:
        raise UserError(
            f"--config {file}: unknown [evaluate] key {unknown[0]!r}; known: "
            + ", ".join(sorted(EVALUATE_KEYS))
        )
    _check_conditions(list(table.get("conditions", [])))
    _check_variants(table.get("variants", {}))
    if "terrain" in table:
        _terrain_configs(["nonflat"], table["terrain"])  # names an unknown terrain field
    if "benchmark" in table:
        from gaitgraph.benchmark import parse_benchmark

        parse_benchmark(table["benchmark"], "[evaluate.benchmark]")  # names a bad key
    if "ablation" in data:
        from gaitgraph.ablation_config import parse_ablation

        try:
            parse_ablation(data["ablation"])
        except ValueError as exc:
            raise UserError(f"--config {file}: {exc}") from None
        table = {**table, ABLATION_TABLE: data["ablation"]}
    return table


def _check_conditions(conditions: list) -> None:
    for i, cond in enumerate(conditions):
        if not isinstance(cond, dict) or "name" not in cond:
            raise UserError(f"conditions[{i}]: expected a table with a 'name'")
        bad = sorted(set(cond) - set(CONDITION_KEYS) - {"name"})
        if bad:
            raise UserError(
                f"conditions[{i}] ({cond['name']}): unknown key {bad[0]!r}; known: "
                + ", ".join(sorted(CONDITION_KEYS))
            )
    names = [str(c["name"]) for c in conditions]
    if len(set(names)) != len(names):
        raise UserError(f"conditions: names must be distinct, got {names}")


def _check_variants(variants: Any) -> None:
    """Each ``[evaluate.variants.NAME]``: a registered base controller, known keys, an
    options table, a perception name; a variant's name is not a registered controller's."""
    from sim.control.controllers import controller_names

    if not isinstance(variants, Mapping):
        raise UserError("[evaluate.variants]: expected one table per variant")
    known = controller_names()
    for name, variant in variants.items():
        where = f"[evaluate.variants.{name}]"
        if not isinstance(variant, Mapping):
            raise UserError(f"{where}: expected a table with 'controller'")
        bad = sorted(set(variant) - set(VARIANT_KEYS))
        if bad:
            raise UserError(f"{where}: unknown key {bad[0]!r}; known: {', '.join(VARIANT_KEYS)}")
        if name in known:
            raise UserError(f"{where}: the name of a registered controller; choose another")
        if variant.get("controller") not in known:
            raise UserError(
                f"{where} controller: expected one of {', '.join(known)}, "
                f"got {variant.get('controller')!r}"
            )
        if not isinstance(variant.get("options", {}), Mapping):
            raise UserError(f"{where} options: expected a table of controller options")
        if "perception" in variant and variant["perception"] not in (
            "ground_truth", "depth_camera"
        ):  # fmt: skip
            raise UserError(
                f"{where} perception: expected ground_truth or depth_camera, "
                f"got {variant['perception']!r}"
            )


def _base_controller(settings: EvaluationSettings, name: str) -> str:
    """The registered controller a name runs: a variant's ``controller``, else itself."""
    variant = settings.variants.get(name)
    return str(variant["controller"]) if variant is not None else name


def _condition_changes(cond: Mapping[str, Any]) -> dict[str, float]:
    return {k: float(v) for k, v in cond.items() if k in CONDITION_KEYS}


def _apply_condition(config, index: int, cond: Mapping[str, Any]):
    changes = _condition_changes(cond)
    # the condition keys are the fields of sim.episodes.faults.FaultConfig (EpisodeConfig.faults)
    try:
        new = dataclasses.replace(config, faults=dataclasses.replace(config.faults, **changes))
    except ValueError as exc:
        raise UserError(f"conditions[{index}] ({cond['name']}): {exc}") from None
    return new


def _graph_file(name: str, graphs: Mapping[str, Any]) -> str:
    """The graph spec an inference controller uses: --graph NAME=FILE, else the shipped one."""
    from training.models import pretrained_path

    if name in graphs:
        file = FilePath(graphs[name])
        if not file.is_file():
            raise UserError(f"--graph: no such file for {name}: {file}")
        return str(file)
    preset = _CONTROLLER_GRAPHS.get(name)
    if preset is None:
        raise UserError(f"--graph: controller {name!r} needs a graph file (--graph {name}=FILE)")
    file = pretrained_path(preset)
    if not file.is_file():
        raise UserError(
            f"--controllers: {name} needs the trained {preset} model ({file}), which does not "
            "exist yet: run 'gaitgraph train ga' and 'gaitgraph train fit', or pass "
            f"--graph {name}=FILE"
        )
    return str(file)


def inference_options(name: str, backend: str, graphs: Mapping[str, Any]) -> dict[str, Any]:
    """Controller options: none for baseline/fixed; backend and graph file otherwise."""
    if name in _NO_BACKEND:
        return {}
    return {"backend": backend, "graph_file": _graph_file(name, graphs)}


def default_controllers() -> list[str]:
    """Every registered controller except ``fixed`` (it needs params) and
    inference controllers whose shipped model has not been trained yet."""
    from sim.control.controllers import controller_names
    from training.models import pretrained_path

    def ready(name: str) -> bool:
        preset = _CONTROLLER_GRAPHS.get(name)
        return preset is None or pretrained_path(preset).is_file()

    return [name for name in controller_names() if name != "fixed" and ready(name)]


def _as_list(value) -> list[str]:
    if isinstance(value, (list, tuple)):
        return [str(v) for v in value]
    return [t.strip() for t in str(value).split(",") if t.strip()]


def load_paths(path_numbers: Sequence[str] | None, path_file: str | None):
    from sim.world.paths import BUILTIN_PATHS, builtin_path, load_path_csv

    if path_file is not None:
        return [load_path_csv(path_file)]
    paths = []
    for item in path_numbers or [str(n) for n in BUILTIN_PATHS]:
        try:
            number = int(item)
        except ValueError:
            number = -1
        if number not in BUILTIN_PATHS:
            raise UserError(f"--paths: {item!r} is not a built-in path {list(BUILTIN_PATHS)}")
        paths.append(builtin_path(number))
    return paths


def _terrain_configs(terrains: Sequence[str], overrides: Mapping[str, Any]):
    from sim.world.terrain import TerrainConfig

    bad = [t for t in terrains if t not in TERRAINS]
    if bad or not terrains:
        raise UserError(f"--terrains: expected a comma list of {', '.join(TERRAINS)}, got {bad}")
    if not isinstance(overrides, Mapping):
        raise UserError("[evaluate.terrain]: expected a table of TerrainConfig fields")
    known = {f.name for f in dataclasses.fields(TerrainConfig)} - {"kind"}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise UserError(
            f"[evaluate.terrain]: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}"
        )
    try:
        nonflat = TerrainConfig(kind="ramp_along_path", **overrides)
    except (TypeError, ValueError) as exc:
        raise UserError(f"[evaluate.terrain]: {exc}") from exc
    return {"flat": TerrainConfig(kind="flat"), "nonflat": nonflat}


def _terrains_of(settings: EvaluationSettings) -> dict[str, Any]:
    """label -> TerrainConfig of the evaluation's terrains, in order.

    Without an ``[evaluate.benchmark]`` table: ``flat``, ``nonflat`` (the
    ``[evaluate.terrain]`` ramp) and ``FAMILY@LEVEL`` (a family of the shipped
    configs/benchmark.toml at any level, m). With one: every cell of the benchmark unless
    ``terrains`` names some, which may be its cells or its families at other levels.
    """
    from gaitgraph.benchmark import parse_benchmark, shipped_families, terrain_cell, terrain_cells

    if not settings.terrains:
        raise UserError("--terrains: expected a comma list of terrains, got none")
    if settings.benchmark is None:
        cells: dict[str, Any] = {}
        families = None  # read on demand: flat/nonflat need no file
        others: tuple[str, ...] = TERRAINS
    else:
        spec = parse_benchmark(settings.benchmark)
        cells = {c.label: c.config for c in terrain_cells(spec)}
        if tuple(settings.terrains) == TERRAINS:  # not chosen: every cell
            return cells
        families = dict(spec.families)
        others = ("flat",) if spec.flat else ()
    out: dict[str, Any] = {}
    for item in settings.terrains:
        if item in cells:
            out[item] = cells[item]
        elif settings.benchmark is None and item in TERRAINS:
            out[item] = _terrain_configs([item], settings.terrain)[item]
        elif settings.benchmark is not None and item == "flat":
            from sim.world.terrain import TerrainConfig

            out[item] = TerrainConfig(kind="flat")
        else:
            if families is None:  # the shipped families; their names for a bad item's message
                families = shipped_families() if "@" in item or _shipped() else {}
            cell = terrain_cell(item, families, others)
            out[cell.label] = cell.config
    return out


def _shipped() -> bool:
    from gaitgraph.benchmark import BENCHMARK_CONFIG

    return BENCHMARK_CONFIG.is_file()


def episode_seed(seed: int, repeat: int) -> int:
    """Seed of repeat ``repeat`` in every cell: ``SeedSequence([seed, repeat])``."""
    import numpy as np

    return int(np.random.SeedSequence([int(seed), int(repeat)]).generate_state(1)[0])


def terrain_seed(seed: int) -> int:
    """Seed of an episode's terrain: ``SeedSequence([episode seed, 1])``, the stream
    :mod:`sim.episodes.rollout` derives when a terrain has no seed (so setting it changes
    nothing)."""
    import numpy as np

    return int(np.random.SeedSequence([int(seed), 1]).generate_state(1)[0])


def _controller_options(settings: EvaluationSettings, controllers: Sequence[str]) -> dict:
    from sim.control.controllers import controller_names, make_controller

    known = controller_names()
    for name in controllers:
        if name not in known and name not in settings.variants:
            raise UserError(
                f"--controllers: unknown controller {name!r}; known: "
                + ", ".join([*known, *settings.variants])
            )
    unused = sorted(set(settings.controller_options) - set(controllers))
    if unused:
        raise UserError(f"--option: {unused} are not among the controllers {list(controllers)}")
    options = {}
    for name in controllers:
        base = _base_controller(settings, name)
        variant = settings.variants.get(name, {})
        graphs = dict(settings.graphs)
        if base != name:  # a variant: --graph NAME=FILE, else its table's graph, else the base's
            if name in settings.graphs:
                graphs[base] = settings.graphs[name]
            elif "graph" in variant:
                graphs[base] = str(variant["graph"])
        extra = {**dict(variant.get("options", {})), **settings.controller_options.get(name, {})}
        opts = {**inference_options(base, settings.backend, graphs), **extra}
        try:
            make_controller(base, opts)  # a bad option fails here, once, not in every episode
        except TypeError as exc:  # an option the controller does not take
            raise UserError(
                f"--option: controller {name!r} does not take the options {sorted(extra)}: {exc}"
            ) from exc
        except ValueError as exc:  # a value the controller refuses, named by it
            raise UserError(f"--option: controller {name!r}: {exc}") from None
        options[name] = opts
    return options


def _episode_config(settings: EvaluationSettings, perception: str | None = None, **fields: Any):
    from sim.episodes.rollout import EpisodeConfig

    try:
        return EpisodeConfig(
            time_limit_s=float(settings.time_limit_s),
            replan_period_s=float(settings.replan_period_s),
            perception=perception or settings.perception,
            lookahead_m=settings.lookahead_m,
            control_period_steps=int(settings.control_period_steps),
            goal_tolerance_m=float(settings.goal_tolerance_m),
            **fields,
        )
    except (TypeError, ValueError) as exc:
        raise UserError(f"[evaluate]: {exc}") from None


def plan_episodes(settings: EvaluationSettings) -> list[PlannedEpisode]:
    """Every episode of an evaluation, in cell order: condition, controller, path,
    terrain, repeat. Raises :class:`UserError` on a bad setting, before anything runs."""
    controllers = list(settings.controllers or default_controllers())
    options = _controller_options(settings, controllers)
    paths = load_paths(settings.paths, settings.path_file)
    terrains = _terrains_of(settings)
    conditions = list(settings.conditions)
    _check_conditions(conditions)
    base: list[PlannedEpisode] = []
    for controller in controllers:
        for path in paths:
            for label in terrains:
                for r in range(int(settings.repeats)):
                    seed = episode_seed(settings.seed, r)
                    terrain = terrains[label]
                    if terrain.seed is None:  # each repeat its own obstacles
                        terrain = dataclasses.replace(terrain, seed=terrain_seed(seed))
                    config = _episode_config(
                        settings,
                        path=path,
                        controller=_base_controller(settings, controller),
                        controller_options=options[controller],
                        terrain=terrain,
                        terrain_label=label,
                        seed=seed,
                        perception=settings.variants.get(controller, {}).get("perception"),
                    )
                    base.append(PlannedEpisode((controller, path.name, label, "none", seed),
                                               config, "none"))  # fmt: skip
    if not conditions:
        return base
    planned = []
    for i, cond in enumerate(conditions):
        name = str(cond["name"])
        for ep in base:
            key = (*ep.key[:3], name, ep.key[4])
            planned.append(PlannedEpisode(key, _apply_condition(ep.config, i, cond), name))
    return planned


def episode_key(record: Mapping[str, Any]) -> tuple[str, str, str, str, int]:
    """The key of an ``episodes.jsonl`` record (condition ``none`` when it has none)."""
    return (
        str(record["controller"]),
        str(record["path"]),
        str(record["terrain"]),
        str(record.get("condition", "none")),
        int(record["seed"]),
    )


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        for k in sorted(value, key=str):
            _flatten(f"{prefix}.{k}" if prefix else str(k), value[k], out)
    elif isinstance(value, (list, tuple)):
        out[prefix] = json.loads(json.dumps([_plain(v) for v in value]))
    else:
        out[prefix] = _plain(value)


def _plain(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def _file_sha256(file: FilePath) -> str:
    return hashlib.sha256(file.read_bytes()).hexdigest()


def _graph_digest(spec_file: str) -> str:
    """sha256 over a graph spec and the weights file it names (both change results)."""
    spec = FilePath(spec_file)
    digest = hashlib.sha256(spec.read_bytes())
    try:
        weights = json.loads(spec.read_text()).get("weights")
    except (json.JSONDecodeError, AttributeError, UnicodeDecodeError):
        weights = None
    if isinstance(weights, str) and (spec.parent / weights).is_file():
        digest.update(_file_sha256(spec.parent / weights).encode())
    return digest.hexdigest()


def result_settings(planned: Sequence[PlannedEpisode]) -> dict[str, Any]:
    """The settings that change an evaluation's results, flat and readable (name -> value).

    Names: ``episode.<EpisodeConfig field>`` (shared by every episode; the nested sim,
    motor and geometry settings too), ``terrain.<label>.<field>``,
    ``controller.<name>.<option>`` (with ``graph_sha256``: the graph spec and weights),
    ``condition.<name>.<fault>`` (the fault values each condition runs with) and
    ``path.<name>.sha256`` (of the waypoints). The key fields (controller, path,
    terrain, condition, seed) are not settings.
    """
    out: dict[str, Any] = {}
    if not planned:
        return out
    first = planned[0].config
    shared = {f.name: getattr(first, f.name) for f in dataclasses.fields(first)}
    for name in (*_PER_EPISODE_FIELDS, *CONDITION_KEYS):
        shared.pop(name, None)
    # faults: per condition (below); the env's reward weights and first-decision CPG do not
    # change an episode's results (run_episode takes the controller's formulation)
    for name in ("faults", "reward", "formulation"):
        shared.pop(name, None)
    shared["motor"] = dataclasses.replace(shared["motor"], torque_scale=1.0)  # a fault value
    _flatten("episode", shared, out)
    for ep in planned:
        config = ep.config
        controller, path, terrain, condition, _seed = ep.key
        if f"controller.{controller}" not in out:
            out[f"controller.{controller}"] = controller
            options = dict(config.controller_options)
            if "graph_file" in options:  # its content counts, not where it lies
                graph_file = options.pop("graph_file")
                out[f"controller.{controller}.graph_sha256"] = _graph_digest(graph_file)
            _flatten(f"controller.{controller}", options, out)
            if config.controller != controller:  # a variant: what it runs, its perception
                out[f"controller.{controller}.variant_of"] = config.controller
                if config.perception != first.perception:
                    out[f"controller.{controller}.perception"] = config.perception
        if f"terrain.{terrain}.kind" not in out:
            terrain_fields = dataclasses.asdict(config.terrain)
            if config.terrain.seed == terrain_seed(ep.key[4]):
                terrain_fields.pop("seed")  # derived from the episode seed (in the key)
            _flatten(f"terrain.{terrain}", terrain_fields, out)
        if f"path.{path}.sha256" not in out:
            xy = json.dumps([[round(float(v), 9) for v in row] for row in config.path.xy])
            out[f"path.{path}.sha256"] = hashlib.sha256(xy.encode()).hexdigest()
        if f"condition.{condition}" not in out:
            out[f"condition.{condition}"] = condition
            for k, v in _condition_of(ep).items():
                out[f"condition.{condition}.{k}"] = v
    return {k: out[k] for k in sorted(out)}


def _condition_of(ep: PlannedEpisode) -> dict[str, float]:
    """The fault values an episode runs with (read back from its config)."""
    faults, motor = ep.config.faults, ep.config.motor
    return {
        "perception_noise_m": faults.perception_noise_m,
        "depth_noise_m": faults.depth_noise_m,
        "encoder_drift_rad_s": faults.encoder_drift_rad_s,
        "torque_scale": motor.torque_scale * faults.torque_scale,
        "control_latency_s": faults.control_latency_s,
    }


def settings_hash(settings: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON of :func:`result_settings`."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def summarize_cells(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One cell per (controller, path, terrain), in first-seen order (SPEC §8 ``cells``)."""
    cells: dict[tuple, list] = {}
    for rec in records:
        cells.setdefault((rec["controller"], rec["path"], rec["terrain"]), []).append(rec)
    out = []
    for (controller, path, terrain), recs in cells.items():
        errors = [r["crosstrack_mean_m"] for r in recs if r["crosstrack_mean_m"] is not None]
        errors = [e for e in errors if math.isfinite(e)]
        out.append(
            {
                "controller": controller,
                "path": path,
                "terrain": terrain,
                "episodes": len(recs),
                "crosstrack_mean_m": sum(errors) / len(errors) if errors else None,
                "success_rate": sum(bool(r["success"]) for r in recs) / len(recs),
            }
        )
    return out
