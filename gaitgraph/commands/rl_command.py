"""``gaitgraph train rl``: PPO on a factor graph policy in the path-following env (SPEC §7.2)."""

from __future__ import annotations

import click

from gaitgraph.interrupts import (
    exit_code,
    exit_now,
    resume_command,
    signals_as_interrupts,
)
from gaitgraph.output import emit_json, json_option, progress_bar

__all__ = ["train_rl"]


@click.command("rl")
@click.option(
    "--graph",
    default=None,
    help="fig5, kent2021 or a spec file (.json/.toml) whose variables are gait "
    "parameters (default: the config's, else fig5).",
)
@click.option(
    "--init",
    type=click.Choice(["shipped", "random"]),
    default=None,
    help="Start from the trained weights (shipped) or seeded random networks "
    "(default: the config's, else shipped).",
)
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None,
              help="TOML file with an [rl] table (configs/rl.toml).")  # fmt: skip
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="runs/rl",
              show_default=True, help="Checkpoint, log, curve and policy go here.")  # fmt: skip
@click.option("--resume", is_flag=True, help="Continue the run in --out from its checkpoint.")
@click.option("--updates", type=click.IntRange(min=1), default=None, help="Override ppo.updates.")
@click.option("--executor", type=click.Choice(["serial", "process", "ray"]), default=None,
              help="Where episodes run (default: the config's, else process).")  # fmt: skip
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes / local ray CPUs (default: the CPUs available).")  # fmt: skip
@click.option("--ray-address", default=None, help="An existing ray cluster (with --executor ray).")
@click.option("--seed", type=int, default=None, help="Override ppo.seed.")
@json_option
def train_rl(graph, init, config_file, out_dir, resume, updates, executor, workers,
             ray_address, seed, as_json) -> None:  # fmt: skip
    """Train a factor graph's networks by PPO in gaitgraph/PathFollowing-v0.

    Writes DIR/checkpoint.safetensors (after every update; --resume continues exactly),
    DIR/log.csv, DIR/learning_curve.png and DIR/policy.json + .safetensors, which
    `gaitgraph evaluate --graph proposed=DIR/policy.json` accepts.
    """
    from gaitgraph.rl_config import read_rl_config, rl_config
    from training.rl import train_rl as run

    config = rl_config(read_rl_config(config_file), updates, seed, graph=graph, init=init,
                       executor=executor, workers=workers, ray_address=ray_address)  # fmt: skip
    bars: list = []

    def on_start(done: int, total: int) -> None:
        bars.append(progress_bar(total=total, initial=done, desc="train rl", unit="update",
                                 disable=as_json))  # fmt: skip

    def progress(row: dict) -> None:
        bar = bars[0]
        bar.update(row["update"] - bar.n)
        bar.set_postfix(ret=f"{row['mean_return']:.2f}", success=f"{row['success_rate']:.2f}")

    done: list[int] = []

    def progress_and_count(row: dict) -> None:
        done.append(row["update"])
        progress(row)

    with signals_as_interrupts() as signals:
        try:
            summary = run(config, out_dir, resume=resume, progress=progress_and_count,
                          on_start=on_start, deferred=signals.deferred)  # fmt: skip
        except KeyboardInterrupt as caught:  # Interrupted, or what Ray made of it (received)
            signals.acknowledge()  # first: nothing may cut the clean-up short (as evaluate, ga)
            exc = signals.received(caught)
            for bar in bars:
                bar.close()
            finished = f"updates 1..{done[-1]} done" if done else "no update done this run"
            click.echo(
                f"gaitgraph: interrupted; {finished}, checkpoint in {out_dir}; resume with: "
                f"{resume_command()}",
                err=True,
            )
            exit_now(exit_code(exc))  # the checkpoint of every finished update is on disk
        finally:
            for bar in bars:
                bar.close()
    if as_json:
        emit_json(summary)
    else:
        click.echo(f"wrote {summary['policy']} ({summary['updates']} updates) in {out_dir}")
