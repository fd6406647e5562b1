"""pgm on UAI 2014 competition problems: a whole folder, a time limit per problem.

``benchmarks/bench_uai.py DIR --task MAR|PR|MAP [--method exact|auto|search] [--time-limit S]
[--memory-budget BYTES] [--max-memory-gb G] [--pyagrum] [--problems A,B] [--out DIR]``

Every model ``DIR/X.uai`` (or ``X.uai.gz``) with its evidence ``X.uai.evid`` and
reference ``X.uai.<TASK>`` runs in a subprocess of its own, killed at ``--time-limit``
seconds after its imports (default 20: the UAI short limit) and held to
``--max-memory-gb`` of address space (default 8). The child reads the model, answers the task with
``pgm.infer.uai_task.solve`` (``--method exact``, the default: exact contraction within
``--memory-budget``, default 8 GB; ``--method auto``: exact when the tree's estimated
cost fits, else IJGP for MAR, importance sampling with the tightened mini-bucket (its
upper bound and a lower bound) for PR and the MAP search (with its dual bound and gap)
for MAP, see ``pgm.infer.auto_rule``; ``--method search``:
MAP by the approximate search alone, no exact try), and compares the answer with the
reference:

- MAR: max and mean Hellinger distance over the unobserved variables,
  H(p, q) = sqrt(½ Σ (√p − √q)²) (the reference renormalised: it has 6 digits);
- PR: |log10 Z − ref|;
- MAP: log10 of our assignment's value and of the reference assignment's value, both
  scored on the model (the reference is an anytime solver's, not proven optimal), their
  difference and its share of |ref| (``map_rel``).

With ``--pyagrum`` the same problem runs a second time in its own subprocess on pyAgrum
3's ``ShaferShenoyMRFInference`` (MAR only; its MRF inference normalises and gives no
log Z), built from our tables (:func:`pgm.interop_pyagrum.to_pyagrum_mrf`: pyAgrum's own
``.uai`` reader reads tables transposed). Both run single-threaded (BLAS through
threadpoolctl inside ``pgm``; ``OPENBLAS_NUM_THREADS=1`` and pyAgrum's thread count 1).

Columns: ``answered`` (yes / timeout / refused: beyond the memory budget / error),
errors, ``solve_s`` (inference after reading), ``solve_user_s`` / ``solve_sys_s`` (its
CPU seconds in user code and in the kernel, where page faults on fresh memory count),
``read_s``, ``wall_s`` (the child from
the moment its imports are done, which it says on its stdout: reading, building, solving,
comparing, exiting; the limit applies to it), ``startup_s`` (interpreter start and the
imports, torch's among them: a fixed cost of the machine, seconds when it is loaded),
``peak_mb``
(the child's peak resident set, ``ru_maxrss``), ``load`` (the machine's 1-minute load
average when the child ended: timings on a shared machine are only comparable at
similar load), ``method`` (what ran; for an approximation its iterations and whether it
converged), ``exact``, ``upper_bound_log10`` and ``lower_bound_log10`` (PR by an approximation:
the tightened mini-bucket bound on log10 Z, and the sampling's lower bound at 95 %). Writes
``OUT/uai_<task>[_<dir name>].md`` (per problem and per family) and ``.csv``.

Without arguments (as ``make bench`` runs it): the committed subset
``tests/data/uai2014/MAR``, and SPEC §9's goal "UAI 2014 MAR problem (each), 2 cores:
≤ 20 s, every problem answered, ≤ 8 GB" is recorded.
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DIR = ROOT / "tests" / "data" / "uai2014" / "MAR"
TASKS = ("MAR", "PR", "MAP")


def problems(folder: Path, task: str) -> list[tuple[str, Path]]:
    """(name, model path) of every model in ``folder`` that has a ``task`` reference."""
    out = []
    for path in sorted(folder.iterdir()):
        name = path.name
        if name.endswith(".uai.gz"):
            stem = name[: -len(".gz")]
        elif name.endswith(".uai"):
            stem = name
        else:
            continue
        if (folder / f"{stem}.{task}").is_file():
            out.append((stem[: -len(".uai")], path))
    return out


def family(name: str) -> str:
    """``ObjectDetection_12`` → ``ObjectDetection``; ``2bitcomp_5.cnf`` → ``cnf``."""
    if name.endswith(".cnf") or ".cnf" in name:
        return "cnf"
    return re.sub(r"_\d+$", "", name)


# -- the child: one problem, one engine ---------------------------------------------------


def _hellinger(p, q) -> float:
    import numpy as np

    return float(np.sqrt(0.5 * np.sum((np.sqrt(p) - np.sqrt(q)) ** 2)))


def child(model: str, task: str, engine: str, budget: int, method: str = "exact") -> dict:
    import numpy as np

    from pgm.formats import read_evidence, read_graph, read_result

    stem = model[: -len(".gz")] if model.endswith(".gz") else model
    t0 = time.perf_counter()
    graph = read_graph(model)
    evidence = read_evidence(f"{stem}.evid")
    reference = read_result(f"{stem}.{task}")
    read_s = time.perf_counter() - t0
    row: dict = {"read_s": read_s}
    # collect the reading's garbage first, for both engines: otherwise a full collection
    # (~0.08 s with torch and numba loaded) may fall inside the timed solve or not,
    # which decides the ratio on problems solved in a few hundredths of a second
    gc.collect()
    t1 = time.perf_counter()
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    if engine == "pyagrum":
        if task != "MAR":
            return {**row, "answered": "n/a", "method": "pyagrum"}
        import pyagrum as gum

        from pgm.interop_pyagrum import to_pyagrum_mrf

        gum.setNumberOfThreads(1)
        mrf = to_pyagrum_mrf(graph)
        inference = gum.ShaferShenoyMRFInference(mrf)
        names = graph.variable_names
        inference.setEvidence({names[v]: x for v, x in evidence.items()})
        inference.makeInference()
        marginals = [
            None if v in evidence else np.asarray(inference.posterior(names[v]).toarray())
            for v in range(len(names))
        ]
        row.update(method="pyagrum ShaferShenoyMRF", exact=True)
    else:
        from pgm.infer.uai_task import solve

        answer = solve(graph, evidence, task, method=method, memory_budget=budget)
        marginals = answer.marginals
        if "ijgp" in answer.stats:
            rep = answer.stats["ijgp"]
            how = (
                f"{rep['iterations']} it, {'converged' if rep['converged'] else rep['stopped']}, "
                f"clusters ≤ {rep['largest_cluster']}"
            )
        elif "wmb" in answer.stats:  # PR by importance sampling with the tightened bound
            rep = answer.stats["wmb"]
            how = (
                f"{rep['iterations']} WMB it, {answer.stats['samples']} samples, "
                f"mini-buckets ≤ {rep['largest']}"
            )
        elif answer.method == "contract":
            width = answer.stats.get("width", math.nan)
            how = f"{answer.stats.get('optimiser')}, width {width:.1f}"
        else:  # the MAP search: "proven" when its bound met its value
            how = "proven" if answer.exact else "not proven"
        row.update(method=f"{answer.method} ({how})", exact=answer.exact)
        if "upper_bound_log10" in answer.stats:
            row["upper_bound_log10"] = answer.stats["upper_bound_log10"]
        if "lower_bound_log10" in answer.stats:  # at stats["confidence"]
            row["lower_bound_log10"] = answer.stats["lower_bound_log10"]
    row["solve_s"] = time.perf_counter() - t1
    cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    # the solve's CPU in user code and in the kernel (page faults: fresh memory)
    row["solve_user_s"] = cpu1.ru_utime - cpu0.ru_utime
    row["solve_sys_s"] = cpu1.ru_stime - cpu0.ru_stime
    row["answered"] = "yes"
    if task == "MAR":
        h = []
        for v, p in enumerate(marginals):
            if v in evidence:
                continue
            q = reference.marginals[v] / reference.marginals[v].sum()
            h.append(_hellinger(np.asarray(p), q))
        row["max_hellinger"] = max(h) if h else 0.0
        row["mean_hellinger"] = statistics.fmean(h) if h else 0.0
    elif task == "PR":
        row["log10_z"] = answer.log10_z
        row["ref_log10_z"] = reference.log10_z
        row["pr_error"] = abs(answer.log10_z - reference.log10_z)
    else:
        from pgm.tables import evaluate

        tables = evaluate(graph, None)
        ref_value = float(tables.score(np.array([reference.assignment]))[0])
        row["log10_value"] = answer.log_value / math.log(10)
        row["ref_log10_value"] = ref_value / math.log(10)
        row["map_diff"] = row["log10_value"] - row["ref_log10_value"]
        row["map_rel"] = row["map_diff"] / abs(row["ref_log10_value"] or 1.0)
        if answer.stats.get("upper_bound") is not None:  # approximate: the bound, the gap
            row["ub_log10_value"] = answer.stats["upper_bound"] / math.log(10)
            row["gap_log10"] = row["ub_log10_value"] - row["log10_value"]
    return row


# -- the parent -------------------------------------------------------------------------


def run_one(model: Path, task: str, engine: str, args) -> dict:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    limit_bytes = int(args.max_memory_gb * 1e9)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))

    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--child",
        str(model),
        "--task",
        task,
        "--engine",
        engine,
        "--memory-budget",
        str(args.memory_budget),
        "--method",
        args.method,
    ]
    started = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=limit,
    )
    # the limit runs from the child's "ready" (its imports done: the interpreter and
    # torch's import are a fixed cost of the machine, not of the problem)
    ready = proc.stdout.readline()
    t0 = time.perf_counter()
    startup = t0 - started
    if not ready.startswith("ready"):
        proc.kill()
        out, err = proc.communicate()
        tail = ((err or "").strip().splitlines() or ["no output"])[-1][:160]
        return {"answered": "error", "startup_s": startup, "note": tail}
    try:
        stdout, stderr = proc.communicate(timeout=args.time_limit)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return {
            "answered": "timeout",
            "wall_s": time.perf_counter() - t0,
            "startup_s": startup,
            "load": os.getloadavg()[0],
        }

    wall = time.perf_counter() - t0
    load = os.getloadavg()[0]
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    lines = [x for x in stdout.splitlines() if x.startswith("{")]
    if proc.returncode != 0 or not lines:
        last = (stderr.strip().splitlines() or ["no output"])[-1]
        kind = "refused" if last.startswith("MemoryBudgetError") else "error"
        tail = last[:160]
        return {"answered": kind, "wall_s": wall, "load": load, "note": tail}
    row = json.loads(lines[-1])
    row["wall_s"] = wall
    row["startup_s"] = startup
    row["load"] = load
    # ru_maxrss of the children so far (kB): the largest child, hence a lower bound for
    # this one when an earlier child was larger; the child's own figure is exact
    row["peak_mb"] = row.pop("own_peak_kb", max(after, before)) / 1e3
    return row


FIELDS = [
    "problem",
    "engine",
    "answered",
    "max_hellinger",
    "mean_hellinger",
    "log10_z",
    "ref_log10_z",
    "pr_error",
    "log10_value",
    "ref_log10_value",
    "map_diff",
    "map_rel",
    "ub_log10_value",
    "gap_log10",
    "upper_bound_log10",
    "lower_bound_log10",
    "solve_s",
    "solve_user_s",
    "solve_sys_s",
    "read_s",
    "wall_s",
    "startup_s",
    "peak_mb",
    "load",
    "method",
    "exact",
    "note",
]


def _fmt(value) -> str:
    if value is None or value == "":
        return "—"
    if isinstance(value, float):
        if math.isnan(value):
            return "—"
        return f"{value:.2e}" if 0 < abs(value) < 1e-2 else f"{value:.3f}"
    return str(value)


def family_table(rows: list[dict], task: str) -> list[str]:
    err = {"MAR": "max_hellinger", "PR": "pr_error", "MAP": "map_diff"}[task]
    head = [
        "family",
        "engine",
        "answered",
        f"worst {err}",
        "mean of max_hellinger" if task == "MAR" else "—",
        "mean of mean_hellinger" if task == "MAR" else "—",
        "exact answers",
        "median solve_s",
        "max solve_s",
        "max wall_s",
        "max peak_mb",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((family(r["problem"]), r["engine"]), []).append(r)
    for (fam, engine), rs in sorted(groups.items()):
        ok = [r for r in rs if r.get("answered") == "yes"]
        errs = [abs(r[err]) for r in ok if r.get(err) is not None]
        if task == "MAP":
            errs = [r[err] for r in ok if r.get(err) is not None]
        worst = (max(errs) if task != "MAP" else min(errs)) if errs else None
        mean_h = statistics.fmean(r["max_hellinger"] for r in ok) if ok and task == "MAR" else None
        mean_mean = (
            statistics.fmean(r["mean_hellinger"] for r in ok) if ok and task == "MAR" else None
        )
        solve = [r["solve_s"] for r in ok]
        cells = [
            fam,
            engine,
            f"{len(ok)}/{len(rs)}",
            _fmt(worst),
            _fmt(mean_h),
            _fmt(mean_mean),
            str(sum(bool(r.get("exact")) for r in ok)),
            _fmt(statistics.median(solve)) if solve else "—",
            _fmt(max(solve)) if solve else "—",
            _fmt(max(r.get("wall_s", float("nan")) for r in rs)),
            _fmt(max((r.get("peak_mb") or 0.0) for r in ok)) if ok else "—",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", nargs="?", default=str(DEFAULT_DIR))
    ap.add_argument("--task", choices=TASKS, default="MAR")
    ap.add_argument("--time-limit", type=float, default=20.0, help="seconds per problem")
    ap.add_argument("--memory-budget", type=int, default=8_000_000_000, help="bytes (pgm)")
    ap.add_argument("--max-memory-gb", type=float, default=8.0, help="address space per child")
    ap.add_argument("--pyagrum", action="store_true", help="also run pyAgrum (MAR)")
    ap.add_argument(
        "--method", choices=("exact", "auto", "search"), default="exact", help="pgm's solver"
    )
    ap.add_argument("--problems", default=None, help="comma-separated names (default: all)")
    ap.add_argument("--out", default=None, help="output folder (default benchmarks/out)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--engine", default="pgm", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child is not None:
        import numpy  # noqa: F401  (the imports before "ready": see run_one)

        import pgm  # noqa: F401

        if args.engine == "pyagrum":
            import pyagrum  # noqa: F401
        print("ready", flush=True)
        try:
            row = child(args.child, args.task, args.engine, args.memory_budget, args.method)
        except ValueError as exc:  # pgm's bad-input and budget errors: one line
            print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
            return 3
        row["own_peak_kb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        print(json.dumps(row))
        return 0
    folder = Path(args.folder)
    todo = problems(folder, args.task)
    if args.problems:
        wanted = set(args.problems.split(","))
        todo = [(n, p) for n, p in todo if n in wanted]
    if not todo:
        print(f"no {args.task} problems in {folder}", file=sys.stderr)
        return 2
    engines = ["pgm"] + (["pyagrum"] if args.pyagrum and args.task == "MAR" else [])
    rows = []
    for name, model in todo:
        for engine in engines:
            row = {"problem": name, "engine": engine, **run_one(model, args.task, engine, args)}
            rows.append(row)
            print(
                f"{name:24s} {engine:8s} {row['answered']:8s} "
                + " ".join(
                    f"{k}={_fmt(row.get(k))}"
                    for k in (
                        "max_hellinger",
                        "pr_error",
                        "map_diff",
                        "solve_s",
                        "wall_s",
                        "peak_mb",
                    )
                    if k in row
                ),
                flush=True,
            )
    out = Path(args.out) if args.out else ROOT / "benchmarks" / "out"
    out.mkdir(parents=True, exist_ok=True)
    tag = (
        f"uai_{args.task}"
        + ("_auto" if args.method == "auto" else "")
        + (
            ""
            if folder.resolve() == DEFAULT_DIR.resolve() or folder.name == args.task
            else f"_{folder.name}"
        )
    )
    with open(out / f"{tag}.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    cols = [c for c in FIELDS if any(c in r for r in rows)]
    md = [
        f"# UAI {args.task}: {folder} (method {args.method}, time limit {args.time_limit:g} s, "
        f"memory budget {args.memory_budget / 1e9:g} GB)",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---|" * len(cols),
    ]
    md += ["| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |" for r in rows]
    md += ["", "Per family:", ""] + family_table(rows, args.task)
    (out / f"{tag}.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    print("\n".join(md[-(len(family_table(rows, args.task))) :]))
    print(f"wrote {out / tag}.md and .csv")
    if argv is None and len(sys.argv) == 1:  # make bench: record SPEC §9's goal
        _record_goals(rows)
    return 0


def _record_goals(rows: list[dict]) -> None:
    from goal_report import record_goal  # beside this script (its folder is on sys.path)

    ours = [r for r in rows if r["engine"] == "pgm"]
    answered = sum(r["answered"] == "yes" for r in ours)
    slowest = max((r.get("wall_s", math.inf) for r in ours), default=math.inf)
    peaks = [r.get("peak_mb") or math.inf for r in ours if r["answered"] == "yes"]
    peak = max(peaks, default=math.inf)  # of the answered problems
    name = "UAI 2014 MAR problem (each), 2 cores"
    record_goal(f"{name}: slowest problem after imports", slowest, "s", 20.0, "<=")
    record_goal(f"{name}: share answered", 100.0 * answered / len(ours), "%", 100.0, ">=")
    record_goal(f"{name}: largest peak memory", peak, "MB", 8000.0, "<=")


if __name__ == "__main__":
    sys.exit(main())
