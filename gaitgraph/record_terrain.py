"""The terrain an episode record ran on, regenerated from the record and its run's manifest.

An evaluation's ``settings.json`` (:mod:`gaitgraph.episode_store`) holds every terrain
cell's :class:`sim.world.terrain.TerrainConfig` fields as ``terrain.<label>.<field>``;
the seed is there when the config fixed it, else it is the episode's terrain seed
(:func:`gaitgraph.protocol.terrain_seed` of the record's ``seed``, as
:func:`gaitgraph.protocol.plan_episodes` sets it). The obstacles are then
:func:`sim.world.terrain.make_terrain` of that config along the episode's path (the
built-in path of that name when the record's ``path_xy`` is it, else ``path_xy``): the
same call the env makes, so the same boxes. Without a manifest the terrain is unknown
(None): nothing is guessed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["record_obstacles", "record_terrain_config"]


def record_terrain_config(record: Mapping[str, Any], manifest: Mapping[str, Any] | None):
    """The :class:`TerrainConfig` (with its seed) of ``record``'s episode, or None when
    ``manifest`` (the run's ``settings.json``) is None or does not describe the record's
    terrain label."""
    from gaitgraph.protocol import terrain_seed
    from sim.world.terrain import TerrainConfig

    if not manifest:
        return None
    settings = manifest.get("settings", manifest)
    prefix = f"terrain.{record['terrain']}."
    values = {k[len(prefix) :]: v for k, v in settings.items() if k.startswith(prefix)}
    if "kind" not in values:
        return None
    known = {f.name for f in dataclasses.fields(TerrainConfig)}
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items() if k in known}
    if fields.get("seed") is None:
        fields["seed"] = terrain_seed(int(record["seed"]))
    return TerrainConfig(**fields)


def _episode_path(record: Mapping[str, Any]):
    from sim.world.paths import Path, builtin_path

    xy = np.asarray(record["path_xy"], dtype=float)
    name = str(record["path"])
    if name in ("1", "2", "3"):
        builtin = builtin_path(int(name))
        # the record's waypoints are rounded to 1e-6 m: the built-in path is the one run
        if builtin.xy.shape == xy.shape and np.allclose(builtin.xy, xy, atol=1e-5):
            return builtin
    return Path(name, xy)


def record_obstacles(
    record: Mapping[str, Any], manifest: Mapping[str, Any] | None
) -> np.ndarray | None:
    """Obstacle rows (M, 6) [cx, cy, size_x, size_y, height, yaw] (m, rad) of ``record``'s
    terrain, or None when it cannot be regenerated (see :func:`record_terrain_config`)."""
    from sim.world.terrain import make_terrain

    config = record_terrain_config(record, manifest)
    if config is None:
        return None
    return make_terrain(config, _episode_path(record)).obstacles
