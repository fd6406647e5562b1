"""``gaitgraph demo``: the README's main job, one path-following episode end to end
(options and printing; the episode is :func:`gaitgraph.single_episode.run_demo`)."""

from __future__ import annotations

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
    from gaitgraph.single_episode import run_demo

    summary = run_demo(controller, path_number, terrain, seed, out_dir, gif, backend)
    if as_json:
        emit_json(summary)
        return
    success, reason = summary["success"], summary["failure_reason"]
    outcome = "reached the end" if success else f"failed ({reason})"
    click.echo(
        f"{controller} on path {path_number} ({terrain}): {outcome}; mean crosstrack "
        f"{summary['crosstrack_mean_m']:.3f} m over {summary['sim_s']:.0f} s simulated "
        f"in {summary['wall_s']:.1f} s"
    )
    click.echo(f"path plot: {summary['plot']}")
    if gif:
        click.echo(f"animation: {summary['gif']}")
