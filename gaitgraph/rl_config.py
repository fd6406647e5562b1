"""The ``[rl]`` table of an RL config file (``configs/rl.toml``) and the command line's
overrides of it, as a :class:`training.rl.RLConfig`: the library behind ``gaitgraph
train rl`` (SPEC §7.2; the training itself is :func:`training.rl.train_rl`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gaitgraph.errors import UserError
from gaitgraph.toml_file import read_table

__all__ = ["benchmark_variants", "read_rl_config", "rl_config"]


def read_rl_config(path: str | Path | None) -> dict:
    """The `[rl]` table of an RL config file, `[rl.env] benchmark = FILE` expanded."""
    if path is None:
        return {}
    file = Path(path)
    rl = read_table(file, "rl")
    env = dict(rl.get("env", {}))
    if "benchmark" in env:
        env = benchmark_variants(env, file.parent)
        rl["env"] = env
    return rl


#: [evaluate] keys of a benchmark config that every training episode copies
_EPISODE_KEYS = ("perception", "time_limit_s", "replan_period_s")


def benchmark_variants(env: dict, base: Path) -> dict:
    """``[rl.env] benchmark = FILE``: the training variants are the benchmark's paths x
    terrain cells (flat + every family at every level) with its perception and episode
    settings; FILE is relative to the RL config's folder. Returns the env table with
    ``variants`` in place of ``benchmark``."""
    from dataclasses import asdict

    from gaitgraph.benchmark import parse_benchmark, terrain_cells
    from gaitgraph.protocol import read_config

    env = dict(env)
    file = base / str(env.pop("benchmark"))
    if "variants" in env or "paths" in env or "terrains" in env:
        raise UserError("[rl.env]: give benchmark, or variants / paths x terrains, not both")
    if not file.is_file():
        raise UserError(f"[rl.env] benchmark: no such file: {file}")
    try:  # the evaluate reader: a typo in the benchmark file is named, not ignored
        table = read_config(file)
    except UserError as exc:
        raise UserError(f"[rl.env] benchmark: {exc}") from None
    if "benchmark" not in table:
        raise UserError(f"[rl.env] benchmark {file}: no [evaluate.benchmark] table")
    cells = terrain_cells(parse_benchmark(table["benchmark"], f"{file}: [evaluate.benchmark]"))
    common = {k: table[k] for k in _EPISODE_KEYS if k in table}
    common.update(env.pop("common", {}))
    env["variants"] = [
        {**common, "path": p, "terrain": asdict(cell.config), "terrain_label": cell.label}
        for cell in cells
        for p in table.get("paths", [1, 2, 3])
    ]
    return env


def rl_config(
    table: dict[str, Any],
    updates: int | None = None,
    seed: int | None = None,
    **overrides: Any,
):
    """The :class:`training.rl.RLConfig` of an ``[rl]`` table (:func:`read_rl_config`)
    with ``overrides`` of its top-level keys (graph, init, executor, workers,
    ray_address) and of ``ppo.updates`` / ``ppo.seed``; None = not given."""
    from training.rl import RLConfig

    data = dict(table)
    for key, value in overrides.items():
        if value is not None:
            data[key] = value
    ppo = dict(data.get("ppo", {}))
    if updates is not None:
        ppo["updates"] = updates
    if seed is not None:
        ppo["seed"] = seed
    data["ppo"] = ppo
    return RLConfig.from_dict(data)
