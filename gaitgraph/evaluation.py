"""Running an evaluation into its results folder, and rebuilding a folder's report
(SPEC §8): the library behind ``gaitgraph evaluate`` and ``gaitgraph report``.

:func:`run_evaluation` is the whole of ``gaitgraph evaluate`` minus the option parsing
and the printing: plan the episodes of an :class:`~gaitgraph.protocol.EvaluationSettings`
(:func:`gaitgraph.protocol.plan_episodes`), open the folder
(:class:`gaitgraph.episode_store.EpisodeStore`: a fresh folder, or ``resume=True`` to run
only the episodes it does not hold yet), run them on the settings' executor appending
each as it finishes, then write ``cells.json``, the tables and the path plots
(:func:`write_results`). A command that must report an interrupt (how many episodes are
saved) uses the steps, :class:`EvaluationRun`.

Interrupts: a ``KeyboardInterrupt`` (or :class:`gaitgraph.interrupts.Interrupted`) in
:meth:`EvaluationRun.run` stops the workers at once and propagates; every episode
finished until then is on disk and ``resume=True`` continues. Turning SIGINT/SIGTERM into
that exception, the exit codes and the one-line message are the command's
(``gaitgraph.interrupts``, ``gaitgraph.commands.sim_commands``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaitgraph.episode_store import (
    EPISODES_FILE,
    ERRORS_FILE,
    EpisodeStore,
    order_records,
    read_episodes,
    read_manifest,
)
from gaitgraph.errors import UserError
from gaitgraph.output import to_jsonable
from gaitgraph.protocol import (
    EvaluationSettings,
    PlannedEpisode,
    plan_episodes,
    result_settings,
    summarize_cells,
)
from training.atomic import write_atomic

__all__ = [
    "ABLATION_FILE",
    "CELLS_FILE",
    "EvaluationResult",
    "EvaluationRun",
    "read_comparisons",
    "read_results",
    "run_evaluation",
    "write_comparisons",
    "write_results",
]

CELLS_FILE = "cells.json"
#: an ablation's comparisons, kept beside its records (:func:`write_comparisons`)
ABLATION_FILE = "ablation.json"

#: ``progress(done, total)``: episodes of this run finished (saved or failed) of those to run
Progress = Callable[[int, int], None]
#: a factory of context managers that a signal must not cut (``signals_as_interrupts.deferred``)
Deferred = Callable[[], contextlib.AbstractContextManager]


@dataclass(frozen=True)
class EvaluationResult:
    """What an evaluation wrote: ``cells`` (:func:`gaitgraph.protocol.summarize_cells`:
    crosstrack in m, success rate in [0, 1]), the folder ``out``, the number of episode
    records it holds, and ``failed``: episodes of this run that raised (in
    ``out/errors.jsonl``; ``resume=True`` runs them again)."""

    cells: list[dict[str, Any]]
    out: Path
    episodes: int
    failed: int = 0

    def summary(self) -> dict[str, Any]:
        """``{"cells": ..., "out": ...}``: the content of ``cells.json`` and of ``--json``."""
        return {"cells": self.cells, "out": str(self.out)}

    @property
    def errors_file(self) -> Path:
        return self.out / ERRORS_FILE


def write_results(records: Sequence[Mapping[str, Any]], out: str | Path) -> dict[str, Any]:
    """Write ``out/cells.json`` and, when there are records, the report of ``records``
    (table1.md/.csv, or table2.md with fault conditions, and paths_<terrain>.png:
    :func:`gaitgraph.report.write_report`); return the summary ``{"cells", "out"}``."""
    from gaitgraph.report import write_report

    out = Path(out)
    records = list(records)
    summary = {"cells": summarize_cells(records), "out": str(out)}
    with open(out / CELLS_FILE, "w") as fh:
        json.dump(to_jsonable(summary), fh, indent=1, allow_nan=False)
    if records:  # every episode may have raised (errors.jsonl): no tables then
        write_report(records, out, faults=any("condition" in r for r in records))
        comparisons = read_comparisons(out)
        if comparisons:
            from gaitgraph.ablation_report import write_ablation
            from sim.world.robot import RobotGeometry

            write_ablation(records, comparisons, out, mass_kg=RobotGeometry().total_mass_kg)
    return summary


def write_comparisons(comparisons: Sequence[Any], out: str | Path) -> None:
    """Keep an ablation's comparisons in ``out/ablation.json`` (so that ``gaitgraph report``
    rebuilds ``ablation.md`` from the folder alone)."""
    table = {"comparisons": [dataclasses.asdict(c) for c in comparisons]}
    write_atomic(Path(out) / ABLATION_FILE, json.dumps(table, indent=1) + "\n")


def read_comparisons(out: str | Path) -> tuple[Any, ...]:
    """The comparisons kept in ``out/ablation.json`` (none when there is no such file)."""
    from gaitgraph.ablation_config import parse_ablation

    file = Path(out) / ABLATION_FILE
    if not file.is_file():
        return ()
    try:
        return parse_ablation(json.loads(file.read_text()), str(file))
    except (ValueError, json.JSONDecodeError) as exc:
        raise UserError(f"{file}: {exc}") from None


def read_results(directory: str | Path) -> tuple[list[dict[str, Any]], bool]:
    """The episode records of a results folder in plan (cell) order, and whether a torn
    last line was left out (``gaitgraph report``). Raises :class:`UserError` when the
    folder has no ``episodes.jsonl`` or it holds no episodes."""
    out = Path(directory)
    file = out / EPISODES_FILE
    if not file.is_file():
        raise UserError(f"report: {directory} has no {EPISODES_FILE}")
    records, intact = read_episodes(file)
    if not records:
        raise UserError(f"report: {file} holds no episodes")
    torn = intact < file.stat().st_size
    manifest = read_manifest(out)
    plan = [tuple(k) for k in manifest["plan"]] if manifest else []
    return order_records(records, plan), torn


class EvaluationRun:
    """One evaluation opened on its results folder (a context manager; see :meth:`open`).

    ``planned``: every episode of the settings, in cell order; ``todo``: those the folder
    does not hold yet; :attr:`saved`: the records the folder holds now.
    """

    def __init__(
        self,
        settings: EvaluationSettings,
        planned: Sequence[PlannedEpisode],
        store: EpisodeStore,
        runner: Any = None,
    ) -> None:
        from sim.episodes.runner import Runner

        self.settings = settings
        self.planned = list(planned)
        self.store = store
        self.todo = [ep for ep in self.planned if not store.has(ep.key)]
        self.failed = 0
        # sim.episodes.runner.Runner; open() makes it, to join a cluster before writing
        self.runner = runner or Runner(settings.executor, settings.workers, settings.ray_address)

    @classmethod
    def open(
        cls,
        settings: EvaluationSettings,
        out_dir: str | Path,
        resume: bool = False,
        command: Sequence[str] = (),
    ) -> EvaluationRun:
        """Plan ``settings`` and open ``out_dir`` for it (created if missing).

        Without ``resume`` the folder must hold no evaluation; with it, the folder's
        settings must be these (:class:`UserError` names the first that differs).
        ``command``: the command-line arguments, kept in ``settings.json``.
        """
        from sim.episodes.runner import Runner

        planned = plan_episodes(settings)
        if settings.ablation:  # a comparison of a variant the run lacks fails before any run
            names = {ep.key[0] for ep in planned}
            compared = {n for c in settings.ablation for n in (c.reference, c.variant)}
            missing = sorted(compared - names)
            if missing:
                raise UserError(
                    f"[ablation]: {missing[0]!r} is compared but not among the controllers"
                )
        runner = Runner(settings.executor, settings.workers, settings.ray_address)
        if settings.ray_address is not None:
            # an existing cluster that cannot be joined (address, token) fails here, before
            # the folder is written, so the same command works once the cause is fixed
            runner.connect()
        try:
            store = EpisodeStore.open(
                Path(out_dir), result_settings(planned), [ep.key for ep in planned], resume,
                command,
            )  # fmt: skip
            if settings.ablation:
                write_comparisons(settings.ablation, store.directory)
        except BaseException:
            runner.close()
            raise
        return cls(settings, planned, store, runner)

    @property
    def out(self) -> Path:
        return self.store.directory

    @property
    def saved(self) -> int:
        """Episode records in the folder now (held before this run and finished in it)."""
        return len(self.store.records)

    @property
    def episodes_file(self) -> Path:
        return self.store.directory / EPISODES_FILE

    def __enter__(self) -> EvaluationRun:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the folder's episode file and the runner (idempotent)."""
        self.store.close()
        self.runner.close()

    def run(self, progress: Progress | None = None, deferred: Deferred | None = None) -> int:
        """Run :attr:`todo` on the settings' executor, appending each finished episode to
        the folder at once (an episode that raised goes to ``errors.jsonl``); return how
        many raised. ``deferred()`` guards each write (so that a signal lands between
        records). On any exception, an interrupt included, the workers are stopped
        without waiting for the episodes in flight and the exception propagates.
        """
        from sim.episodes.runner import RunFailure

        guard = deferred or contextlib.nullcontext
        conditions = bool(self.settings.conditions)
        todo = self.todo
        # an exception (an interrupt too) stops the workers without waiting: Runner.__exit__
        with self.runner as runner:
            configs = [ep.config for ep in todo]
            for done, (index, result) in enumerate(runner.imap_unordered(configs), 1):
                ep = todo[index]
                with guard():
                    if isinstance(result, RunFailure):
                        self.store.append_error(ep.key, result.reason)
                        self.failed += 1
                    else:
                        record = result.to_record()
                        record["controller"] = ep.key[0]  # a variant's name, if one
                        if conditions:
                            record["condition"] = ep.condition
                        self.store.append(record)
                if progress is not None:
                    progress(done, len(todo))
        return self.failed

    def finish(self) -> EvaluationResult:
        """Write ``cells.json``, the tables and the plots of every record the folder holds
        (:func:`write_results`), in plan order."""
        records = self.store.ordered_records()
        summary = write_results(records, self.out)
        return EvaluationResult(summary["cells"], self.out, len(records), self.failed)


def run_evaluation(
    settings: EvaluationSettings,
    out_dir: str | Path,
    resume: bool = False,
    progress: Progress | None = None,
    command: Sequence[str] = (),
) -> EvaluationResult:
    """Run the evaluation ``settings`` into ``out_dir`` and write its report.

    ``resume=True`` continues a folder written with the same settings (an interrupted
    run, or one whose plan grew), running only the episodes it lacks; ``progress(done,
    total)`` is called as episodes finish. Episodes that raised are counted in
    :attr:`EvaluationResult.failed` (not results; a resume runs them again). A
    ``KeyboardInterrupt`` stops the workers and propagates, the folder resumable.
    """
    with EvaluationRun.open(settings, out_dir, resume, command) as evaluation:
        evaluation.run(progress)
    return evaluation.finish()
