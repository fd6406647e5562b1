"""``gaitgraph train ga|fit`` and ``gaitgraph plot field``."""

from __future__ import annotations

from pathlib import Path

import click

from gaitgraph.errors import UserError
from gaitgraph.output import emit_json, json_option

__all__ = ["plot_field", "train_fit"]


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
@click.option("--seed", type=int, default=0, show_default=True)
@json_option
def train_fit(graphs, mappings, out_dir, epochs, seed, as_json) -> None:
    """Fit the factor networks of the presets on the GA mappings and save them."""
    from training.fit import FitConfig
    from training.models import fit_preset

    graphs = graphs or ("fig5", "kent2021")
    if mappings and len(mappings) != len(graphs):
        raise UserError(f"--mapping: give one per --graph ({len(graphs)}), got {len(mappings)}")
    kwargs = {"seed": seed} if epochs is None else {"seed": seed, "epochs": epochs}
    config = FitConfig(**kwargs)
    results = []
    for i, name in enumerate(graphs):
        mapping = mappings[i] if mappings else None
        if mapping is not None and not Path(mapping).is_file():
            raise UserError(f"--mapping: no such file: {mapping}")
        summary = fit_preset(name, mapping, out_dir, config)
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
