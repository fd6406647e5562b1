"""``gaitgraph evaluate``, ``gaitgraph report``, ``gaitgraph render`` and ``gaitgraph plot
paths`` (SPEC §8): option parsing, SIGINT/SIGTERM and printing only. Running an
evaluation and its report is :mod:`gaitgraph.evaluation` (the protocol
:mod:`gaitgraph.protocol`, the results folder :mod:`gaitgraph.episode_store`); one
episode rendered, or the executed paths drawn, :mod:`gaitgraph.single_episode`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path as FilePath
from typing import Any

import click

from gaitgraph.episode_store import EPISODES_FILE
from gaitgraph.errors import UserError
from gaitgraph.interrupts import (
    exit_code,
    exit_now,
    resume_command,
    signals_as_interrupts,
)
from gaitgraph.options import parse_option_value, split_scoped_option
from gaitgraph.output import emit_json, json_option, progress_bar
from gaitgraph.protocol import TERRAINS

__all__ = ["evaluate", "plot_paths", "render", "report"]


def _split(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return [t.strip() for t in str(text).split(",") if t.strip()]


def _graph_options(items: tuple[str, ...]) -> dict[str, str]:
    graphs = {}
    for item in items:
        name, sep, file = item.partition("=")
        if not sep or not name or not file:
            raise UserError(f"--graph: expected CONTROLLER=SPEC_FILE, got {item!r}")
        graphs[name.strip()] = file.strip()
    return graphs


def _controller_option_items(items: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """``CONTROLLER.KEY=VALUE`` items -> {controller: {key: value}} (gaitgraph.options)."""
    options: dict[str, dict[str, Any]] = {}
    for item in items:
        name, key, text = split_scoped_option(item, "CONTROLLER")
        options.setdefault(name, {})[key] = parse_option_value(text)
    return options


def _progress(total: int, label: str):
    bar = progress_bar(total=total, desc=label, file=sys.stderr, disable=None, leave=False)

    def update(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    return bar, update


@click.command("evaluate")
@click.option(
    "--config",
    "config_file",
    type=click.Path(dir_okay=False, exists=True),
    default=None,
    help="TOML file with an [evaluate] table (see the module help).",
)
@click.option(
    "--controllers",
    default=None,
    help="Comma list, e.g. baseline,kent2021,proposed (default: all that exist).",
)
@click.option("--paths", "paths_text", default=None, help="Comma list of built-in paths (1,2,3).")
@click.option(
    "--path-file",
    type=click.Path(dir_okay=False),
    default=None,
    help="A user path: CSV with header x,y (metres).",
)
@click.option(
    "--terrains",
    default=None,
    help="Comma list of flat, nonflat and FAMILY@LEVEL: a terrain family of "
    "configs/benchmark.toml (boards, ramp_along_path) at a maximum obstacle height in m, "
    "e.g. flat,boards@0.15,ramp_along_path@0.20.",
)
@click.option("--repeats", type=int, default=None, help="Episodes per cell (default 1).")
@click.option("--seed", type=int, default=None, help="Seed of the protocol (default 0).")
@click.option("--backend", default=None, help="Inference backend of inference controllers.")
@click.option(
    "--graph",
    "graph_items",
    multiple=True,
    help="CONTROLLER=SPEC_FILE: the trained graph an inference controller uses "
    "(default: the shipped fig5 for proposed, kent2021 for kent2021).",
)
@click.option(
    "--option",
    "option_items",
    multiple=True,
    metavar="CONTROLLER.KEY=VALUE",
    help="An option of one controller, e.g. proposed.top_k=8 or proposed.time_weight=0 "
    "(repeatable; VALUE is read as JSON). See sim.control.inference_controllers for the options.",
)
@click.option(
    "--executor",
    type=click.Choice(["serial", "process", "ray"]),
    default=None,
    help="How episodes run (default process).",
)
@click.option("--ray-address", default=None, help="An existing ray cluster (with --executor ray).")
@click.option("--workers", type=int, default=None, help="Worker processes / local ray CPUs.")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Results folder (default results/evaluate).",
)
@click.option(
    "--resume",
    is_flag=True,
    help="Continue the evaluation in --out: run only the episodes it does not hold yet "
    "(refused when it was written with other settings).",
)
@json_option
def evaluate(config_file, controllers, paths_text, path_file, terrains, repeats, seed, backend,
             graph_items, option_items, executor, ray_address, workers, out_dir, resume,
             as_json) -> None:  # fmt: skip
    """Run path-following episodes and write episodes.jsonl (SPEC §8).

    Cells are controllers x paths x terrains, each run --repeats times; repeat r uses
    the seed SeedSequence([seed, r]) in every cell. Each finished episode is appended to
    DIR/episodes.jsonl at once (DIR/settings.json holds the settings); at the end DIR
    gets cells.json, table1.md/.csv (or table2.md with fault conditions) and the path
    plots. Ctrl-C (or SIGTERM) stops within seconds, keeping every finished episode, and
    prints the command that resumes (--resume). A --config TOML file may hold the same
    settings in an [evaluate] table (keys: controllers, paths, path_file, terrains,
    repeats, seed, backend, executor, ray_address, workers, time_limit_s,
    replan_period_s, perception, lookahead_m, control_period_steps, an
    [evaluate.terrain] table of sim.world.terrain.TerrainConfig fields for the non-flat
    terrain, [evaluate.controller_options.NAME] tables and [[evaluate.conditions]]);
    options win. Unknown keys are refused.
    """
    from gaitgraph.evaluation import EvaluationRun
    from gaitgraph.protocol import EvaluationSettings, read_config

    table = read_config(config_file)
    settings = EvaluationSettings.from_table(
        table,
        controllers=_split(controllers),
        paths=_split(paths_text),
        path_file=path_file,
        terrains=_split(terrains),
        repeats=repeats,
        seed=seed,
        backend=backend,
        executor=executor,
        ray_address=ray_address,
        workers=workers,
        graphs=_graph_options(graph_items),
        controller_options=_controller_option_items(option_items),
    )
    if path_file is not None and paths_text is not None:
        raise UserError("use either --paths or --path-file, not both")
    out = FilePath(out_dir or os.path.join("results", "evaluate"))
    root = click.get_current_context().find_root()
    argv = (root.obj or {}).get("argv", sys.argv[1:])  # main(argv)'s, in-process too
    evaluation = EvaluationRun.open(settings, out, resume, argv)
    bar, update = _progress(len(evaluation.todo), "episodes")
    with evaluation, signals_as_interrupts() as signals:
        try:
            evaluation.run(update, signals.deferred)
        except KeyboardInterrupt as caught:  # Interrupted, or what Ray made of it (received)
            signals.acknowledge()  # first: nothing may cut the clean-up short
            exc = signals.received(caught)
            bar.close()  # (the workers are stopped already: EvaluationRun.run)
            extra = ["--out", str(evaluation.out)] if out_dir is None else []
            click.echo(
                f"gaitgraph: interrupted; {evaluation.saved} of {len(evaluation.planned)} "
                f"episodes saved in {evaluation.episodes_file}; resume with: "
                f"{resume_command(extra=extra)}",
                err=True,
            )
            evaluation.close()
            exit_now(exit_code(exc))
        finally:
            bar.close()
    result = evaluation.finish()
    _print_cells(result.summary(), as_json)
    if not as_json:
        click.echo(f"episodes written to {out / EPISODES_FILE}")
    if result.failed:
        click.echo(
            f"gaitgraph: {result.failed} episodes raised an error (see {result.errors_file}); "
            f"--resume runs them again",
            err=True,
        )
        sys.exit(1)


def _print_cells(summary: dict, as_json: bool) -> None:
    """The cells of ``summary`` (:func:`gaitgraph.evaluation.write_results`), one line each
    (or the summary as one JSON object)."""
    if as_json:
        emit_json(summary)
        return
    for c in summary["cells"]:
        err = "n/a" if c["crosstrack_mean_m"] is None else f"{c['crosstrack_mean_m']:.3f} m"
        click.echo(
            f"{c['controller']:>10}  path {c['path']:<8} {c['terrain']:<8} "
            f"episodes {c['episodes']:>3}  crosstrack {err}  success {100 * c['success_rate']:.0f}%"
        )


@click.command("render")
@click.option("--controller", default="baseline", show_default=True)
@click.option("--paths", "path_text", default="1", show_default=True, help="One built-in path.")
@click.option("--path-file", type=click.Path(dir_okay=False), default=None)
@click.option("--terrain", type=click.Choice(list(TERRAINS)), default="nonflat", show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--time-limit", type=float, default=60.0, show_default=True, help="Seconds.")
@click.option("--backend", default="beam", show_default=True)
@click.option("--fps", type=float, default=10.0, show_default=True)
@click.option("--width", type=int, default=320, show_default=True)
@click.option("--height", type=int, default=240, show_default=True)
@click.option(
    "--out",
    "out_file",
    type=click.Path(dir_okay=False),
    required=True,
    help="Output .gif (or .mp4 with imageio-ffmpeg).",
)
@json_option
def render(controller, path_text, path_file, terrain, seed, time_limit, backend, fps, width,
           height, out_file, as_json) -> None:  # fmt: skip
    """Render one episode to a GIF/MP4 (headless TinyRenderer)."""
    from gaitgraph.protocol import EvaluationSettings
    from gaitgraph.single_episode import render_planned_episode
    from sim.episodes.render import RenderSettings

    paths = _split(path_text)
    if path_file is None and (not paths or len(paths) != 1):
        raise UserError("--paths: render takes exactly one path")
    if not str(out_file).lower().endswith((".gif", ".mp4")):
        raise UserError(f"--out: expected a .gif or .mp4 file name, got {out_file!r}")
    if time_limit <= 0:
        raise UserError("--time-limit: expected a positive number of seconds")
    settings = EvaluationSettings(
        controllers=(controller,), paths=None if path_file else tuple(paths),
        path_file=path_file, terrains=(terrain,), seed=seed, backend=backend,
        time_limit_s=time_limit,
    )  # fmt: skip
    summary = render_planned_episode(settings, out_file, RenderSettings(width, height, fps))
    if as_json:
        emit_json(summary)
    else:
        click.echo(
            f"{out_file}: {summary['sim_s']:.1f} s, success {summary['success']}, "
            f"crosstrack {summary['crosstrack_mean_m']:.3f} m"
        )


@click.command("paths")
@click.option(
    "--results",
    type=click.Path(exists=True),
    default=None,
    help="episodes.jsonl (or its folder) whose executed paths to draw.",
)
@click.option("--paths", "path_text", default=None, help="Built-in path to draw (one).")
@click.option("--path-file", type=click.Path(dir_okay=False), default=None)
@click.option("--controller", default=None, help="Only episodes of this controller.")
@click.option("--terrain", type=click.Choice(list(TERRAINS)), default=None)
@click.option("--out", "out_file", type=click.Path(dir_okay=False), required=True, help="PNG file.")
@json_option
def plot_paths(results, path_text, path_file, controller, terrain, out_file, as_json) -> None:
    """Draw a desired path and the executed paths of episodes (desired vs executed)."""
    from gaitgraph.episode_store import read_manifest, read_records
    from gaitgraph.single_episode import plot_result_paths

    records = read_records(results) if results is not None else []
    manifest = None
    if results is not None:  # the run's settings.json gives the obstacles
        folder = FilePath(results)
        manifest = read_manifest(folder if folder.is_dir() else folder.parent)
    summary = plot_result_paths(
        records, out_file, _split(path_text) if path_text else None, path_file,
        controller, terrain, manifest,
    )  # fmt: skip
    if as_json:
        emit_json(summary)
    else:
        click.echo(f"{out_file}: path {summary['path']}, {summary['episodes']} executed paths")


@click.command("report")
@click.argument("directory", type=click.Path(file_okay=False, exists=True))
@json_option
def report(directory, as_json) -> None:
    """Rebuild DIR's tables and path plots from whatever DIR/episodes.jsonl holds.

    Writes cells.json, table1.md/.csv (table2.md when the episodes have fault
    conditions) and paths_<terrain>.png; a partial (interrupted) run gives partial tables.
    """
    from gaitgraph.evaluation import read_results, write_results

    out = FilePath(directory)
    records, torn = read_results(directory)
    if torn:
        click.echo(f"gaitgraph: {out / EPISODES_FILE}: left out a torn last line", err=True)
    _print_cells(write_results(records, out), as_json)
    if not as_json:
        click.echo(f"tables and plots of {len(records)} episodes written to {out}")
