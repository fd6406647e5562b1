"""``gaitgraph demo``: the README's main job, one path-following episode end to end."""

from __future__ import annotations

from pathlib import Path

import click

from gaitgraph.output import emit_json, json_option

__all__ = ["demo"]


@click.command("demo")
@click.option(
    "--controller",
    default="proposed",
    show_default=True,
    help="Controller name (baseline, kent2021, proposed); an inference controller uses "
    "the shipped trained model.",
)
@click.option(
    "--path",
    "path_number",
    type=click.IntRange(1, 3),
    default=1,
    show_default=True,
    help="Built-in path number.",
)
@click.option(
    "--terrain",
    type=click.Choice(["flat", "nonflat"]),
    default="nonflat",
    show_default=True,
    help="nonflat: obstacles rising from 0 to 0.1 m along the path.",
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--out-dir",
    type=click.Path(file_okay=False),
    default="demo_out",
    show_default=True,
    help="Where the path plot (and GIF) go.",
)
@click.option(
    "--gif/--no-gif",
    default=True,
    show_default=True,
    help="Also render the episode to a GIF (about 15 s more).",
)
@click.option("--backend", default="beam", show_default=True, help="Inference backend.")
@json_option
def demo(controller, path_number, terrain, seed, out_dir, gif, backend, as_json) -> None:
    """Follow a built-in path with a controller; print crosstrack and success; plot it.

    The default is the README's main job: the proposed controller with the shipped fig5
    model on path 1 over the non-flat evaluation terrain, with a path plot and a GIF.
    """
    import time

    from gaitgraph.protocol import inference_options
    from sim.episodes.rollout import EpisodeConfig, run_episode
    from sim.evaluation.plots import plot_paths
    from sim.world.paths import builtin_path
    from sim.world.terrain import TerrainConfig

    path = builtin_path(path_number)
    terrain_config = (
        TerrainConfig(kind="flat") if terrain == "flat" else TerrainConfig(kind="ramp_along_path")
    )
    options = inference_options(controller, backend, {})
    config = EpisodeConfig(
        path=path,
        controller=controller,
        controller_options=options,
        terrain=terrain_config,
        terrain_label=terrain,
        seed=seed,
        perception="depth_camera",  # the paper's loop: E from the on-board depth camera
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    result = run_episode(config)
    wall = time.perf_counter() - started
    plot_file = out / f"demo_{controller}_path{path_number}_{terrain}.png"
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

        gif_file = out / f"demo_{controller}_path{path_number}_{terrain}.gif"
        render_episode(config, gif_file)
        summary["gif"] = str(gif_file)
    if as_json:
        emit_json(summary)
        return
    outcome = "reached the end" if result.success else f"failed ({result.failure_reason})"
    click.echo(
        f"{controller} on path {path_number} ({terrain}): {outcome}; mean crosstrack "
        f"{result.crosstrack_mean_m:.3f} m over {summary['sim_s']:.0f} s simulated "
        f"in {wall:.1f} s"
    )
    click.echo(f"path plot: {plot_file}")
    if gif:
        click.echo(f"animation: {summary['gif']}")
