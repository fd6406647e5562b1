"""The closing table of ``make bench``: every goal the bench scripts recorded, met or not.

    python benchmarks/goals.py [--expect NAME ...]

Reads the goal files of ``benchmarks/goal_report.py`` (``benchmarks/out/`` or
``$GAITGRAPH_BENCH_OUT``), prints one line of this machine's speed (two fixed workloads,
``goal_report.machine_speed``), then one Markdown table (goal, measured, limit, the
absolute verdict, reference, ratio, ratio goal, the ratio's verdict, met: the ratio's
verdict where the goal has a reference, else the absolute one) and exits 1 when a goal is
missed, when there is no goal file, or when a script named with ``--expect`` (e.g.
``bench_cpg.py``) recorded nothing (it crashed before measuring).
"""

from __future__ import annotations

import argparse
import json
import sys

from goal_report import machine_speed, output_dir


def _figure(value: float | None) -> str:
    if value is None:
        return "n/a"
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"


def _verdict(met: bool | None) -> str:
    return "—" if met is None else ("yes" if met else "NO")


def _row(r: dict) -> str:
    # records written before references existed carry no ratio fields
    met_absolute = r.get("met_absolute", r["met"])
    cmp, unit = r["comparison"], r["unit"]
    if r.get("ratio_limit") is None:
        reference = ratio = ratio_goal = "—"
    else:
        reference = f"{r['reference_name']}: {_figure(r.get('reference'))} {unit}"
        ratio = _figure(r.get("ratio"))
        ratio_goal = f"{cmp} {_figure(r['ratio_limit'])}"
    return (
        f"| {r['goal']} | {_figure(r['measured'])} {unit} | {cmp} {_figure(r['limit'])} {unit} "
        f"| {_verdict(met_absolute)} | {reference} | {ratio} | {ratio_goal} "
        f"| {_verdict(r.get('met_ratio'))} | {_verdict(r['met'])} | {r['source']} |"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expect", nargs="*", default=[], help="scripts that must report")
    args = parser.parse_args(argv)
    out = output_dir()
    records = []
    for file in sorted(out.glob("*.json")) if out.is_dir() else []:
        records.append(json.loads(file.read_text(encoding="utf-8")))
    if not records:
        print(f"goals: no goal recorded in {out}", file=sys.stderr)
        return 1
    records.sort(key=lambda r: (r["source"], r["goal"]))
    speed = machine_speed()
    print(
        f"machine speed: pure Python {speed['python']:.3f} s, numpy {speed['numpy']:.3f} s "
        f"CPU of the thread (wall {speed['python_wall']:.3f} s, {speed['numpy_wall']:.3f} s; "
        f"fixed workloads of benchmarks/goal_report.py, median of {speed['repeats']}; "
        "smaller is faster)"
    )
    print()
    print(
        "| goal (SPEC §9) | measured | goal | met (absolute) | reference (same run) | ratio "
        "| ratio goal | met (ratio) | met | script |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in records:
        print(_row(r))
    missed = [r["goal"] for r in records if not r["met"]]
    silent = sorted(set(args.expect) - {r["source"] for r in records})
    for name in silent:
        print(f"goals: {name} recorded no goal (did it fail?)", file=sys.stderr)
    if missed:
        print(f"goals: {len(missed)} of {len(records)} missed", file=sys.stderr)
    else:
        print(f"goals: all {len(records)} met")
    return 1 if missed or silent else 0


if __name__ == "__main__":
    sys.exit(main())
