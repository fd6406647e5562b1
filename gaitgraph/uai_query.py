"""``gaitgraph infer`` on a UAI competition task (SPEC §8): evidence files, ``--query
pr``, ``--write-result`` in the competition's format, and the answer's method.

The solving step is one call, :func:`solve_task` (``pgm.infer.uai_task.solve``). With
``--option method=auto`` (the default) a problem whose exact contraction is estimated
too slow or too large is answered approximately, the answer saying so; with
``method=exact`` a problem beyond the budget is refused (exit 2) naming its
contraction width and the memory it would need.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import click

from gaitgraph.errors import UserError
from gaitgraph.output import emit_json

__all__ = ["QUERY_TASKS", "run_uai_query", "solve_task"]

QUERY_TASKS = {"marginals": "MAR", "pr": "PR", "map": "MAP"}  # --query → UAI task


def solve_task(
    graph, evidence: Mapping[int, int], task: str, memory_budget: int | None, method: str = "auto"
):
    """The answer to ``task``: exact contraction when it fits (``auto``: the estimated
    time and memory of :mod:`pgm.infer.auto_rule`), else an approximation (IJGP for MAR
    and PR, BP for MAP, :func:`pgm.infer.uai_task.solve`); ``method="exact"`` refuses
    beyond the budget instead."""
    from pgm.infer.uai_task import solve

    options = {} if memory_budget is None else {"memory_budget": memory_budget}
    return solve(graph, evidence, task, method=method, **options)


def evidence_indices(graph, named: Mapping[str, Any], evidence_file: str | None) -> dict[int, int]:
    """Variable index → value index from ``--evidence`` items (already parsed to names
    and values) or from a ``.evid`` file (not both)."""
    if evidence_file is not None and named:
        raise UserError("give --evidence NAME=VALUE or --evidence-file FILE, not both")
    if evidence_file is not None:
        from pgm.formats import evidence_by_name, read_evidence

        path = Path(evidence_file)
        if not path.is_file():
            raise UserError(f"--evidence-file: no such file: {evidence_file}")
        by_index = read_evidence(path)
        evidence_by_name(graph, by_index, str(path))  # checks indices and values
        return dict(by_index)
    return graph.evidence_indices(named)


def run_uai_query(
    graph,
    query: str,
    evidence: dict[int, int],
    backend: str,
    top_k: int,
    options: Mapping[str, Any],
    write_result: str | None,
    as_json: bool,
) -> None:
    """Answer ``query`` as a UAI task, print it (JSON or text), write the result file."""
    if backend != "exact":
        raise UserError(
            f"--query {query} with --evidence-file / --write-result / pr is answered by exact "
            f"contraction (--backend exact), not {backend!r}"
        )
    if query == "map" and top_k != 1:
        raise UserError("--query map as a UAI task gives the MAP (top-1); use --top-k 1")
    bad = sorted(set(options) - {"memory_budget", "method"})
    if bad:
        raise UserError(f"--query {query}: no option {bad[0]!r} (options: memory_budget, method)")
    method = options.get("method", "auto")
    if method not in ("auto", "exact"):
        raise UserError(f"--option method: expected auto or exact, got {method!r}")
    budget = options.get("memory_budget")
    if budget is not None and (isinstance(budget, bool) or not isinstance(budget, int)):
        raise UserError(f"--option memory_budget: expected bytes (an integer), got {budget!r}")
    task = QUERY_TASKS[query]
    t0 = time.perf_counter()
    answer = solve_task(graph, evidence, task, budget, method)
    elapsed_ms = (time.perf_counter() - t0) * 1e3
    if write_result is not None:
        _write(write_result, answer)
    names = graph.variable_names
    seen = {names[v]: graph.variables[v].values[i] for v, i in sorted(evidence.items())}
    out: dict[str, Any] = {}
    if task == "MAR":
        out["marginals"] = {
            names[v]: {str(s): float(p) for s, p in zip(graph.variables[v].values, probs)}
            for v, probs in enumerate(answer.marginals)
            if v not in evidence
        }
        out["log_partition"] = float(answer.log_z)
    elif task == "PR":
        out["log_partition"] = float(answer.log_z)
        out["log10_partition"] = float(answer.log10_z)
    else:
        assignment = {
            names[v]: graph.variables[v].values[i]
            for v, i in enumerate(answer.assignment)
            if v not in evidence
        }
        out["backend"] = "exact"
        out["candidates"] = [
            {"assignment": assignment, "log_potential": float(answer.log_value), "prob": 1.0}
        ]
    if seen:
        out["evidence"] = seen
    out.update({"method": answer.method, "exact": answer.exact, "elapsed_ms": elapsed_ms})
    if "upper_bound" in answer.stats:  # a guaranteed bound: on log Z (nats) or the MAP value
        out["upper_bound"] = float(answer.stats["upper_bound"])
    if "lower_bound" in answer.stats:  # PR's sampling: a bound on log Z at a confidence
        out["lower_bound"] = float(answer.stats["lower_bound"])
        out["lower_bound_confidence"] = float(answer.stats["confidence"])
    if write_result is not None:
        out["result_file"] = str(write_result)
    if as_json:
        emit_json(out)
        return
    how = f"{answer.method}, {'exact' if answer.exact else 'approximate'}"
    click.echo(f"{task} ({how}) given {len(evidence)} observed variables in {elapsed_ms:.1f} ms")
    if task in ("MAR", "PR"):
        click.echo(f"  log Z = {answer.log_z:.6f} nats (log10 Z = {answer.log10_z:.6f})")
    if task == "MAR":
        for name, probs in out["marginals"].items():
            click.echo(f"  {name}: " + "  ".join(f"{s}={p:.4f}" for s, p in probs.items()))
    if task == "MAP":
        click.echo(f"  log value = {answer.log_value:.6f} nats")
        best = out["candidates"][0]["assignment"]
        click.echo("  " + " ".join(f"{k}={v}" for k, v in best.items()))
    if write_result is not None:
        click.echo(f"wrote {write_result}")


def _write(path: str, answer) -> None:
    from pgm.formats import write_result

    target = Path(path)
    if target.is_dir():
        raise UserError(f"--write-result: {path} is a directory, expected a file name")
    if answer.task == "MAR":
        write_result(target, "MAR", marginals=answer.marginals)
    elif answer.task == "PR":
        write_result(target, "PR", log10_z=answer.log10_z)
    else:
        write_result(target, "MAP", assignment=answer.assignment)
