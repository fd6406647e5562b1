"""``gaitgraph train ga|fit`` and ``gaitgraph plot field``: options, SIGINT/SIGTERM and
printing; a GA run is :mod:`training.ga_run`, a fit :func:`training.models.fit_preset`."""

from __future__ import annotations

from pathlib import Path

import click

from gaitgraph.errors import UserError
from gaitgraph.interrupts import (
    exit_code,
    exit_now,
    rerun_command,
    resume_command,
    signals_as_interrupts,
)
from gaitgraph.output import emit_json, json_option, progress_bar

__all__ = ["plot_field", "train_fit", "train_ga"]


@click.command("field")
@click.option(
    "--curvature",
    type=click.FloatRange(min=0.0),
    default=0.4,
    show_default=True,
    help="Desired curvature c (1/m).",
)
@click.option("--out", "out_file", type=click.Path(dir_okay=False), required=True, help="PNG file.")
@click.option("--extent", type=click.FloatRange(min=0.1), default=None, help="Half-width (m).")
@json_option
def plot_field(curvature: float, out_file: str, extent: float | None, as_json: bool) -> None:
    """Draw the Eq. 7 vector field for a curvature (the paper's Fig. 7)."""
    from training.plots import plot_field as draw

    out = draw(curvature, Path(out_file), extent_m=extent)
    if as_json:
        emit_json({"out": str(out), "curvature": curvature})
    else:
        click.echo(f"wrote {out}")


@click.command("fit")
@click.option(
    "--graph",
    "graphs",
    multiple=True,
    type=click.Choice(["fig5", "kent2021"]),
    help="Which preset(s) to fit (default both: fig5 on the proposed mapping, "
    "kent2021 on the legacy one).",
)
@click.option(
    "--mapping",
    "mappings",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="Mapping CSV per --graph, in the same order (default: the shipped ones).",
)
@click.option(
    "--out-dir",
    type=click.Path(file_okay=False),
    default=None,
    help="Where to write <graph>.json/.safetensors (default: the package's models).",
)
@click.option("--epochs", type=click.IntRange(min=1), default=None, help="Adam steps per factor.")
@click.option(
    "--weight-decay",
    type=click.FloatRange(min=0.0),
    default=None,
    help="One L2 weight decay for every factor (default: each factor's own, chosen by "
    "5-fold cross-validation over 0.001..0.3).",
)
@click.option(
    "--formulation",
    type=click.Choice(["proposed", "legacy"]),
    default=None,
    help="The formulation of the mapping each graph is fitted on (default: each preset's "
    "own; another is an ablation, e.g. fig5 on the legacy mapping).",
)
@click.option(
    "--name",
    "stems",
    multiple=True,
    help="File stem of the outputs per --graph, in the same order (default: the preset's "
    "name; e.g. fig5_range, so the shipped fig5 stays beside it).",
)
@click.option(
    "--sequential-cv",
    is_flag=True,
    help="Train the cross-validation's networks one at a time (the reference; the default "
    "trains each factor's networks as one stack: same result up to float rounding, several "
    "times less CPU).",
)
@click.option("--seed", type=int, default=0, show_default=True)
@json_option
def train_fit(
    graphs,
    mappings,
    out_dir,
    epochs,
    weight_decay,
    formulation,
    stems,
    sequential_cv,
    seed,
    as_json,
) -> None:
    """Fit the factor networks of the presets on the GA mappings and save them."""
    from training.fit import DEFAULT_WEIGHT_DECAY_GRID, FitConfig
    from training.models import fit_preset

    graphs = graphs or ("fig5", "kent2021")
    if mappings and len(mappings) != len(graphs):
        raise UserError(f"--mapping: give one per --graph ({len(graphs)}), got {len(mappings)}")
    if stems and len(stems) != len(graphs):
        raise UserError(f"--name: give one per --graph ({len(graphs)}), got {len(stems)}")
    kwargs: dict = {"seed": seed}
    if epochs is not None:
        kwargs["epochs"] = epochs
    if weight_decay is not None:
        kwargs["weight_decay"] = weight_decay
    config = FitConfig(**kwargs)
    grid = None if weight_decay is not None else DEFAULT_WEIGHT_DECAY_GRID
    results = []
    for i, name in enumerate(graphs):
        mapping = mappings[i] if mappings else None
        if mapping is not None and not Path(mapping).is_file():
            raise UserError(f"--mapping: no such file: {mapping}")
        try:
            summary = fit_preset(
                name, mapping, out_dir, config, grid, formulation=formulation,
                stem=stems[i] if stems else None, batched=not sequential_cv,
            )  # fmt: skip
        except ValueError as exc:  # a mapping of another formulation or a bad name, named
            raise UserError(str(exc)) from None
        results.append(summary)
        if not as_json:
            h = summary["heldout"]
            click.echo(
                f"{name}: {summary['rows']} rows; held-out log-likelihood "
                f"{h['heldout_loglik']:.3f} nats/row (marginal {h['marginal_loglik']:.3f}, "
                f"uniform {h['uniform_loglik']:.3f}); wrote {summary['spec']}"
            )
    if as_json:
        emit_json({"fits": results})


def _floats(option: str, text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise UserError(f"{option}: expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise UserError(f"{option}: expected at least one number")
    return values


def ga_interrupted_message(
    finished: list[int], checkpoint: Path, argv: list[str] | None = None
) -> str:
    """The one line an interrupted ``train ga`` prints: what is kept and the command that
    continues. Before the first generation's checkpoint exists nothing can be resumed, so
    it gives the command to run again (``--resume`` would be refused)."""
    if not Path(checkpoint).exists():
        return (
            "gaitgraph: interrupted; no generation done, nothing saved; run again with: "
            f"{rerun_command(argv)}"
        )
    done = f"generations 0..{finished[-1]} done" if finished else "no new generation done"
    return (
        f"gaitgraph: interrupted; {done}, checkpoint {checkpoint}; resume with: "
        f"{resume_command(argv)}"
    )


@click.command("ga")
@click.option(
    "--cpg",
    "formulation",
    type=click.Choice(["proposed", "legacy"]),
    required=True,
    help="CPG formulation (legacy fixes d = 2).",
)
@click.option(
    "--config",
    "config_file",
    type=click.Path(dir_okay=False, exists=True),
    default=None,
    help="TOML file with a [ga] table (gaitgraph.ga_config; e.g. configs/ga_benchmark_range.toml: "
    "the benchmark's range on both terrain families). Options given here win.",
)
@click.option("--population", type=click.IntRange(min=2), default=None, help="[default: 24]")
@click.option("--generations", type=click.IntRange(min=1), default=None, help="[default: 15]")
@click.option(
    "--rollout-s",
    type=click.FloatRange(min=0.1),
    default=None,
    help="Simulated seconds per individual.  [default: 8.0]",
)
@click.option(
    "--rows-per-combination", type=click.IntRange(min=1), default=None, help="[default: 7]"
)
@click.option("--environments", default=None, help="E values (m), comma-separated.")
@click.option("--behaviours", default=None, help="B values (1/m), comma-separated.")
@click.option("--seed", type=int, default=None, help="[default: 0]")
@click.option(
    "--executor",
    type=click.Choice(["serial", "process", "ray"]),
    default=None,
    help="[default: process]",
)
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Default: all CPUs.")
@click.option("--ray-address", default=None, help="An existing Ray cluster ('auto' or host:port).")
@click.option(
    "--checkpoint",
    type=click.Path(dir_okay=False),
    default=None,
    help="Checkpoint file, rewritten after every generation (default: beside the mapping, "
    "<out>.checkpoint.json).",
)
@click.option(
    "--resume",
    is_flag=True,
    help="Continue from the checkpoint (its settings must match; --generations may grow).",
)
@click.option(
    "--out",
    "out_file",
    type=click.Path(dir_okay=False),
    default=None,
    help="Mapping CSV (default: the package's training/data/mapping_<cpg>.csv).",
)
@click.option(
    "--curves",
    type=click.Path(dir_okay=False),
    default=None,
    help="Also draw best fitness per generation to this PNG.",
)
@click.option("--progress/--no-progress", default=True, show_default=True)
@json_option
def train_ga(
    formulation,
    config_file,
    population,
    generations,
    rollout_s,
    rows_per_combination,
    environments,
    behaviours,
    seed,
    executor,
    workers,
    ray_address,
    checkpoint,
    resume,
    out_file,
    curves,
    progress,
    as_json,
) -> None:
    """Run the genetic algorithm over every (E, B) and write the mapping CSV."""
    import json as json_module

    from gaitgraph.ga_config import check_seeds_disjoint, ga_settings, read_ga_config
    from training.ga_run import ga_config, ga_files, train_mapping
    from training.rollouts import RolloutSettings, family_configs

    chosen = ga_settings(
        read_ga_config(config_file), formulation, population=population,
        generations=generations, rows_per_combination=rows_per_combination, seed=seed,
        environments=_floats("--environments", environments),
        behaviours=_floats("--behaviours", behaviours), rollout_s=rollout_s,
        executor=executor, workers=workers, ray_address=ray_address, out=out_file,
    )  # fmt: skip
    config = ga_config(formulation, **chosen["config"])
    if config.terrains:  # the benchmark's range: never an evaluation's terrain
        family_configs(config.terrains)  # a bad family field is named before anything runs
        check_seeds_disjoint(config)
    rollout_s, executor = chosen["rollout_s"], chosen["executor"]
    workers, ray_address, out_file = chosen["workers"], chosen["ray_address"], chosen["out"]
    generations = config.generations
    settings = RolloutSettings(formulation=formulation, duration_s=rollout_s)
    out, checkpoint = ga_files(formulation, out_file, checkpoint, resume)
    bar = progress_bar(total=generations, unit="gen", disable=not progress or as_json, leave=False)
    finished: list[int] = []

    def on_generation(generation: int, best: dict[str, float]) -> None:
        finished.append(generation)
        bar.update(1)
        bar.set_postfix(best=f"{max(best.values()):.2f}")

    with signals_as_interrupts() as signals:
        try:
            summary = train_mapping(
                config, settings, out, checkpoint, resume, executor, workers, ray_address,
                curves, on_generation,
            )  # fmt: skip
        except KeyboardInterrupt as caught:  # Interrupted, or what Ray made of it (received)
            signals.acknowledge()  # first: nothing may cut the clean-up short
            exc = signals.received(caught)
            bar.close()  # (the workers are stopped already: train_mapping)
            click.echo(ga_interrupted_message(finished, checkpoint), err=True)
            exit_now(exit_code(exc))  # the checkpoint is already on disk
    bar.close()
    if as_json:
        emit_json(summary)
    else:
        click.echo(json_module.dumps(summary, indent=1))
