"""One path-following episode end to end, and the executed paths of a results folder:
the library behind ``gaitgraph demo``, ``gaitgraph render`` and ``gaitgraph plot paths``.

* :func:`run_demo`: the README's main job — a built-in path with a controller (the
  shipped trained model for an inference controller), E from the on-board depth camera,
  a path plot and optionally a GIF; returns the summary ``gaitgraph demo --json`` prints.
* :func:`render_planned_episode`: the one episode an :class:`EvaluationSettings` of one
  controller, path and terrain plans (repeat 0, the evaluation's seeds), rendered to a
  GIF/MP4 with the headless TinyRenderer.
* :func:`plot_result_paths`: the desired path and the executed paths of the episodes of
  ``episodes.jsonl`` records, filtered by path, controller and terrain.

Distances in m, times in s (simulated unless named wall).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path as FilePath
from typing import Any

from gaitgraph.errors import UserError
from gaitgraph.protocol import EvaluationSettings, inference_options, load_paths, plan_episodes

__all__ = ["plot_result_paths", "render_planned_episode", "run_demo"]


def run_demo(
    controller: str = "proposed",
    path_number: int = 1,
    terrain: str = "nonflat",
    seed: int = 0,
    out_dir: str | FilePath = "demo_out",
    gif: bool = True,
    backend: str = "beam",
) -> dict[str, Any]:
    """Follow built-in path ``path_number`` (1-3) with ``controller`` on ``terrain``
    (``flat``, or ``nonflat``: obstacles rising from 0 to 0.1 m along the path) from
    episode seed ``seed``; write ``demo_<controller>_path<n>_<terrain>.png`` (and .gif)
    to ``out_dir``. Returns success, failure_reason, crosstrack_mean_m (m), sim_s
    (simulated s), wall_s (the episode's wall time, s) and the files written.
    """
    from sim.episodes.rollout import EpisodeConfig, run_episode
    from sim.evaluation.plots import plot_paths
    from sim.world.paths import builtin_path
    from sim.world.terrain import TerrainConfig

    path = builtin_path(path_number)
    terrain_config = (
        TerrainConfig(kind="flat") if terrain == "flat" else TerrainConfig(kind="ramp_along_path")
    )
    config = EpisodeConfig(
        path=path,
        controller=controller,
        controller_options=inference_options(controller, backend, {}),
        terrain=terrain_config,
        terrain_label=terrain,
        seed=seed,
        perception="depth_camera",  # the paper's loop: E from the on-board depth camera
    )
    out = FilePath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    result = run_episode(config)
    wall = time.perf_counter() - started
    stem = f"demo_{controller}_path{path_number}_{terrain}"
    plot_file = out / f"{stem}.png"
    plot_paths(
        path, [result.trajectory], plot_file, title=f"{controller}, path {path_number}, {terrain}"
    )
    summary = {
        "controller": controller,
        "path": path_number,
        "terrain": terrain,
        "seed": seed,
        "success": result.success,
        "failure_reason": result.failure_reason,
        "crosstrack_mean_m": result.crosstrack_mean_m,
        "sim_s": float(result.trajectory[-1, 0]) if len(result.trajectory) else 0.0,
        "wall_s": wall,
        "plot": str(plot_file),
    }
    if gif:
        from sim.episodes.render import render_episode

        gif_file = out / f"{stem}.gif"
        render_episode(config, gif_file)
        summary["gif"] = str(gif_file)
    return summary


def render_planned_episode(
    settings: EvaluationSettings, out_file: str | FilePath, render=None
) -> dict[str, Any]:
    """Render the one episode ``settings`` plans (one controller, path and terrain) to
    ``out_file`` (.gif, or .mp4 with imageio-ffmpeg); ``render``: a
    :class:`sim.episodes.render.RenderSettings` (frame size in pixels, frames per simulated s).
    Returns out, success, failure_reason, crosstrack_mean_m (m) and sim_s (simulated s).
    """
    from sim.episodes.render import RenderSettings, render_episode

    planned = plan_episodes(settings)
    if len(planned) != 1:
        raise UserError(f"render: the settings plan {len(planned)} episodes, expected one")
    result = render_episode(planned[0].config, out_file, render or RenderSettings())
    return {
        "out": str(out_file),
        "success": result.success,
        "failure_reason": result.failure_reason,
        "crosstrack_mean_m": result.crosstrack_mean_m,
        "sim_s": result.timings["sim_s"],
    }


def plot_result_paths(
    records: Sequence[dict[str, Any]],
    out_file: str | FilePath,
    paths: Sequence[str] | None = None,
    path_file: str | None = None,
    controller: str | None = None,
    terrain: str | None = None,
    manifest: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Draw one desired path and the executed paths of ``records`` on it to a PNG, with
    each episode's obstacles (regenerated with ``manifest``, the run's settings.json:
    :mod:`gaitgraph.record_terrain`; none without it) and the failed episodes dashed with
    an x where they ended.

    The path is built-in path ``paths[0]`` (``paths``: one name; an empty list means
    every built-in path, refused) or the CSV ``path_file`` (waypoints in m), and then only
    the records of that path are drawn; with neither, the records must all be of one path
    (its waypoints are read from them). ``controller`` and ``terrain`` filter
    the records too. Returns out, path (its name) and episodes (how many were drawn).
    """
    import numpy as np

    from sim.evaluation.plots import plot_paths as draw
    from sim.world.paths import Path

    if paths is not None and path_file:
        raise UserError("use either --paths or --path-file, not both")
    given = paths is not None or bool(path_file)
    desired = load_paths(paths, path_file) if given else []
    if len(desired) > 1:
        raise UserError("--paths: draw one path at a time")
    records = list(records)
    if desired:
        records = [r for r in records if str(r.get("path")) == desired[0].name]
    if controller:
        records = [r for r in records if r.get("controller") == controller]
    if terrain:
        records = [r for r in records if r.get("terrain") == terrain]
    if not desired:
        names = sorted({str(r.get("path")) for r in records})
        if len(names) != 1:
            raise UserError(
                "give --paths (or --path-file) to pick one path; "
                f"the results hold {names or 'none'}"
            )
        desired = [Path(names[0], np.asarray(records[0]["path_xy"], dtype=float))]
    from gaitgraph.record_terrain import record_obstacles

    trajectories = [np.asarray(r["trajectory"], dtype=float) for r in records]
    obstacles = [o for r in records if (o := record_obstacles(r, manifest)) is not None]
    failed = [not r["success"] for r in records]
    # one legend entry per episode while the 10-colour cycle tells them apart; beyond
    # that the legend would fill the figure (matplotlib's layout collapses): one entry
    labels = [f"{r['controller']} {r['terrain']} seed {r['seed']}" for r in records]
    title = (
        f"path {desired[0].name} (dashed, x: failed)" if any(failed) else f"path {desired[0].name}"
    )
    draw(
        desired[0],
        trajectories,
        out_file,
        title=title,
        labels=labels if 0 < len(labels) <= 10 else None,
        obstacles=obstacles,
        failed=failed,
    )
    return {
        "out": str(out_file),
        "path": desired[0].name,
        "episodes": len(records),
        "failed": sum(failed),
        "obstacles_drawn": bool(obstacles),
    }
