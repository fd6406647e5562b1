"""``gaitgraph plot cpg``: the paper's Fig. 2 and Fig. 3 for one CPG formulation."""

from __future__ import annotations

import click

from gaitgraph.output import emit_json, json_option

__all__ = ["plot_cpg"]


@click.command("cpg")
@click.option(
    "--formulation",
    type=click.Choice(["proposed", "legacy"]),
    default="proposed",
    show_default=True,
    help="CPG formulation: Eq. 4-5 (proposed) or the penalty-coupled one of Kent et al.",
)
@click.option(
    "--gait",
    type=click.Choice(["tripod", "wave", "ripple"]),
    default="tripod",
    show_default=True,
    help="Phase offsets k2..k6 of the oscillators.",
)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of Fig. 3's random initial states.")  # fmt: skip
@click.option("--out", "out_file", type=click.Path(dir_okay=False), required=True, help="PNG file.")
@json_option
def plot_cpg(formulation: str, gait: str, seed: int, out_file: str, as_json: bool) -> None:
    """Draw Fig. 2 (ellipse vs rectangle from several initial states) and Fig. 3
    (convergence from random states, a = 1, b = 2) in one PNG."""
    from cpg.plot import plot_cpg as draw

    summary = draw(out_file, formulation, gait, seed=seed)
    if as_json:
        emit_json(summary)
    else:
        click.echo(
            f"wrote {summary['out']} (max |1 - H| after the transient: "
            f"{summary['max_deviation_after_transient']:.3g})"
        )
