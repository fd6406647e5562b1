"""The difficulty benchmark's terrain cells, read from an ``[evaluate.benchmark]`` table
(SPEC §6.11; ``configs/benchmark.toml``, docs/benchmark.md).

.. code-block:: toml

    [evaluate.benchmark]
    levels_m = [0.05, 0.10, 0.15, 0.20, 0.25]   # maximum obstacle heights, m
    flat = true                                 # also flat ground (level 0)
    [evaluate.benchmark.families.ramp_along_path]   # one table per family:
    kind = "ramp_along_path"                    # sim.world.terrain.TerrainConfig fields,
    intensity_per_m2 = 2.0                      # obstacle_height_m excepted (the level)
    [evaluate.benchmark.families.boards]
    kind = "boards"
    board_width_m = 0.0889

Each (family, level) is one terrain cell with the label ``"<family>@<level>"`` (level in
m, 2 decimals, e.g. ``boards@0.15``); flat ground is the cell ``flat`` (family ``flat``,
level 0), shared by every family's curve. :func:`gaitgraph.protocol.plan_episodes`
crosses the cells with the evaluation's controllers, paths and repeats; repeat r has the
same seed on every terrain, so a family's levels share their layout (Poisson boxes,
board spacing) and start offsets: differences between levels are the heights, not the
draws.

Any family at any level from the command line (``--terrains flat,boards@0.15,
ramp_along_path@0.20``): :func:`terrain_cell` reads one label against the families of
the config's ``[evaluate.benchmark]`` table, or, when the config has none, of the shipped
``configs/benchmark.toml`` (:func:`shipped_families`), so the families' parameters stay
in configs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from gaitgraph.errors import UserError

__all__ = [
    "BENCHMARK_CONFIG",
    "BenchmarkSpec",
    "TerrainCell",
    "cell_label",
    "parse_benchmark",
    "shipped_families",
    "terrain_cell",
    "terrain_cells",
]

_KEYS = {"levels_m", "flat", "families"}
#: the shipped benchmark config, whose family tables ``--terrains FAMILY@LEVEL`` uses when
#: the evaluation's config has no ``[evaluate.benchmark]`` table (a checkout's configs/)
BENCHMARK_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "benchmark.toml"


@dataclass(frozen=True)
class TerrainCell:
    """One terrain of the benchmark: ``label`` in the results, ``family``, ``level_m`` (m)."""

    label: str
    family: str
    level_m: float
    config: Any  # sim.world.terrain.TerrainConfig


@dataclass(frozen=True)
class BenchmarkSpec:
    """Levels (m, increasing), whether flat ground is a cell, and the families' base configs."""

    levels_m: tuple[float, ...]
    flat: bool
    families: tuple[tuple[str, Any], ...]  # (name, sim.world.terrain.TerrainConfig at level 0)


def parse_benchmark(table: Any, where: str = "[evaluate.benchmark]") -> BenchmarkSpec:
    """Validate a ``[benchmark]`` table; a mistake raises UserError naming the key."""
    from sim.world.terrain import TerrainConfig

    if not isinstance(table, dict):
        raise UserError(f"{where}: expected a table")
    unknown = sorted(set(table) - _KEYS)
    if unknown:
        raise UserError(f"{where}: unknown key {unknown[0]!r}; known: {sorted(_KEYS)}")
    levels = table.get("levels_m")
    if not (isinstance(levels, list) and levels):
        raise UserError(f"{where}.levels_m: expected a non-empty list of heights (m)")
    for value in levels:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not (ok and math.isfinite(value) and value > 0):
            raise UserError(f"{where}.levels_m: expected heights > 0 (m), got {value!r}")
    if sorted(set(levels)) != list(levels):
        raise UserError(f"{where}.levels_m: expected increasing distinct heights, got {levels}")
    flat = table.get("flat", True)
    if not isinstance(flat, bool):
        raise UserError(f"{where}.flat: expected true or false, got {flat!r}")
    families = table.get("families")
    if not (isinstance(families, dict) and families):
        raise UserError(f"{where}.families: expected one table per terrain family")
    known = {f.name for f in fields(TerrainConfig)} - {"obstacle_height_m", "seed"}
    out = []
    for name, options in families.items():
        key = f"{where}.families.{name}"
        if not isinstance(options, dict):
            raise UserError(f"{key}: expected a table of sim.world.terrain.TerrainConfig fields")
        bad = sorted(set(options) - known)
        if bad:
            raise UserError(f"{key}: unknown key {bad[0]!r}; known: {sorted(known)}")
        if options.get("kind") in (None, "flat"):
            raise UserError(f"{key}.kind: expected a terrain kind with obstacles")
        if name == "flat" or "@" in name:
            raise UserError(f"{key}: a family may not be called 'flat' or contain '@'")
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
        try:
            config = TerrainConfig(**values)
        except (TypeError, ValueError) as exc:
            raise UserError(f"{key}: {exc}") from None
        out.append((str(name), config))
    return BenchmarkSpec(tuple(float(v) for v in levels), flat, tuple(out))


def cell_label(family: str, level_m: float) -> str:
    """``"<family>@<level>"``: the level in m with 2 decimals (``boards@0.15``), more
    where 2 would round it (``boards@0.125``), so two levels never share a label."""
    text = f"{level_m:.2f}"
    return f"{family}@{text if float(text) == level_m else repr(float(level_m))}"


def terrain_cells(spec: BenchmarkSpec) -> list[TerrainCell]:
    """Flat (if asked), then every family at every level, in the spec's order."""
    from sim.world.terrain import TerrainConfig

    cells = [TerrainCell("flat", "flat", 0.0, TerrainConfig(kind="flat"))] if spec.flat else []
    for family, base in spec.families:
        for level in spec.levels_m:
            config = replace(base, obstacle_height_m=level)
            cells.append(TerrainCell(cell_label(family, level), family, level, config))
    return cells


def shipped_families(config_file: str | Path = BENCHMARK_CONFIG) -> dict[str, Any]:
    """family name -> its ``sim.world.terrain.TerrainConfig`` (at level 0), from the
    ``[evaluate.benchmark.families]`` tables of ``config_file`` (default: the shipped
    ``configs/benchmark.toml``). UserError when the file is missing or has none."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    file = Path(config_file)
    if not file.is_file():
        raise UserError(
            f"--terrains: FAMILY@LEVEL takes its family from {file}, which does not exist; "
            "pass --config with an [evaluate.benchmark] table of families"
        )
    with open(file, "rb") as fh:
        table = tomllib.load(fh).get("evaluate", {}).get("benchmark")
    if table is None:
        raise UserError(f"--terrains: {file} has no [evaluate.benchmark] table of families")
    return dict(parse_benchmark(table, f"{file} [evaluate.benchmark]").families)


def terrain_cell(
    item: str, families: Mapping[str, Any], others: tuple[str, ...] = ()
) -> TerrainCell:
    """The cell of a ``--terrains`` item ``FAMILY@LEVEL`` (LEVEL: the maximum obstacle
    height, m, > 0) with the family's config from ``families`` (name -> TerrainConfig).
    A bad item raises UserError naming it, the known families and ``others`` (the other
    labels the caller accepts, e.g. flat and nonflat)."""
    family, sep, text = str(item).strip().rpartition("@")
    expected = ", ".join([*others, *(f"{name}@LEVEL" for name in families)])
    try:
        level = float(text) if sep else math.nan
    except ValueError:
        level = math.nan
    if not sep or family not in families:
        known = ", ".join(families) or "none"
        raise UserError(
            f"--terrains: {item!r} is not a terrain; expected one of {expected} "
            f"(LEVEL = maximum obstacle height in m; known families: {known})"
        )
    if not (math.isfinite(level) and level > 0):
        raise UserError(
            f"--terrains: {item!r}: expected a level (maximum obstacle height, m) > 0 after "
            f"'@', got {text!r}"
        )
    config = replace(families[family], obstacle_height_m=level)
    return TerrainCell(cell_label(family, level), family, level, config)
