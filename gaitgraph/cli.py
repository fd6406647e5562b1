"""The ``gaitgraph`` console script (SPEC §8).

Every sub-command has ``--help``; a user's mistake is one readable line on stderr with
exit code 2 (set ``GAITGRAPH_DEBUG=1`` to see the traceback instead); ``--json`` prints
the result as one JSON object on stdout.
"""

from __future__ import annotations

import importlib
import os
import sys

import click

from gaitgraph import __version__
from gaitgraph.errors import USER_ERRORS
from gaitgraph.interrupts import exit_code

__all__ = ["cli", "main"]


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="gaitgraph")
def cli() -> None:
    """CPG parameter inference with factor graphs, and path-following control of legged robots."""


@cli.group()
def plot() -> None:
    """Draw figures: CPG orbits, a factor graph, the Eq. 7 field, the paths."""


@cli.group()
def train() -> None:
    """Regenerate the training mapping (genetic algorithm) and refit the factors."""


# (module, attribute, group) for every sub-command. A module that does not exist yet is
# skipped, so areas can land one at a time.
_COMMANDS: tuple[tuple[str, str, click.Group], ...] = (
    ("gaitgraph.commands.cpg_commands", "plot_cpg", plot),
    ("gaitgraph.commands.pgm_commands", "infer", cli),
    ("gaitgraph.commands.pgm_commands", "compare_backends", cli),
    ("gaitgraph.commands.pgm_commands", "plot_graph", plot),
    ("gaitgraph.commands.sim_commands", "evaluate", cli),
    ("gaitgraph.commands.sim_commands", "report", cli),
    ("gaitgraph.commands.sim_commands", "render", cli),
    ("gaitgraph.commands.sim_commands", "plot_paths", plot),
    ("gaitgraph.commands.demo_command", "demo", cli),
    ("gaitgraph.commands.training_commands", "train_ga", train),
    ("gaitgraph.commands.training_commands", "train_fit", train),
    ("gaitgraph.commands.training_commands", "plot_field", plot),
    ("gaitgraph.commands.rl_command", "train_rl", train),
)


def _register() -> None:
    for module_name, attr, group in _COMMANDS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:
                continue
            raise
        command = getattr(module, attr, None)
        if command is not None:
            group.add_command(command)


_register()


def _fail(message: str) -> None:
    click.echo(f"gaitgraph: error: {message}", err=True)
    sys.exit(2)


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI and turn user mistakes into one line and exit code 2."""
    debug = os.environ.get("GAITGRAPH_DEBUG", "") not in ("", "0")
    try:
        args = list(sys.argv[1:] if argv is None else argv)
        # obj["argv"]: the command line as given, which results folders record
        rc = cli.main(args=args, prog_name="gaitgraph", standalone_mode=False,
                      obj={"argv": args})  # fmt: skip
    except click.exceptions.Abort as exc:  # click's form of a KeyboardInterrupt
        click.echo("gaitgraph: interrupted", err=True)
        sys.exit(exit_code(exc.__cause__))
    except click.ClickException as exc:
        if debug:
            raise
        message = exc.format_message()
        if isinstance(exc, click.UsageError) and exc.ctx is not None:
            message = f"{exc.ctx.command_path}: {message}"
        _fail(" ".join(message.split()))
    except USER_ERRORS as exc:
        if debug:
            raise
        _fail(" ".join(str(exc).split()) or type(exc).__name__)
    except KeyboardInterrupt as exc:
        click.echo("gaitgraph: interrupted", err=True)
        sys.exit(exit_code(exc))
    sys.exit(rc if isinstance(rc, int) else 0)


if __name__ == "__main__":
    main()
