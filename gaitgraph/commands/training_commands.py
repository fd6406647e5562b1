"""``gaitgraph train ga|fit`` and ``gaitgraph plot field``."""

from __future__ import annotations

from pathlib import Path

import click

from gaitgraph.output import emit_json, json_option

__all__ = ["plot_field"]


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
