"""Re-run some episodes of a committed results file and compare them with their records.

A results file (``episodes.jsonl[.gz]`` or a results folder) was written by ``gaitgraph
evaluate --config CONFIG`` at some commit; this re-plans the same evaluation from CONFIG
(plus the ``--controllers``/``--graph`` it was run with), picks up to ``--count`` of its
episodes (a seeded choice, one per terrain cell), runs them serially with this
checkout's code and compares each new record with the stored one field by field:
success, failure reason, crosstrack, energy, chassis contact, distance, and every
replan's executed parameters and E. Exact equality is the expectation (the simulator
is deterministic); any difference is printed with both values. Exit status 1 if any
episode differs. It tells whether results committed earlier still describe the code.

    python benchmarks/reproduce_records.py docs/results/benchmark --config \\
        configs/benchmark.toml --controllers proposed --count 4
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict

import numpy as np

from gaitgraph.episode_store import read_records
from gaitgraph.protocol import EvaluationSettings, episode_key, plan_episodes, read_config
from sim.episodes.rollout import run_episode

FIELDS = ("success", "failure_reason", "crosstrack_mean_m", "energy_J",
          "chassis_contact_fraction", "distance_m")  # fmt: skip


def differences(stored: dict, new: dict) -> list[str]:
    """Human-readable differences between two records of the same episode."""
    out = [
        f"{k}: {stored.get(k)!r} -> {new.get(k)!r}" for k in FIELDS if stored.get(k) != new.get(k)
    ]
    old_plans, new_plans = stored.get("replans", []), new.get("replans", [])
    if len(old_plans) != len(new_plans):
        out.append(f"replans: {len(old_plans)} -> {len(new_plans)}")
    for i, (a, b) in enumerate(zip(old_plans, new_plans)):
        for k in ("params", "E"):
            if a.get(k) != b.get(k):
                out.append(f"replan {i} {k}: {a.get(k)!r} -> {b.get(k)!r}")
                break
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", help="results folder or episodes.jsonl[.gz]")
    parser.add_argument("--config", required=True)
    parser.add_argument("--controllers", default=None, help="comma list (as evaluated)")
    parser.add_argument("--graph", action="append", default=[], metavar="CONTROLLER=FILE")
    parser.add_argument("--count", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0, help="of the choice of episodes")
    args = parser.parse_args()
    table = read_config(args.config)  # its [evaluate] table
    graphs = {}
    for item in args.graph:
        controller, sep, file = item.partition("=")
        if not sep or not controller or not file:
            parser.error(f"--graph: expected CONTROLLER=FILE, got {item!r}")
        graphs[controller] = file
    controllers = tuple(args.controllers.split(",")) if args.controllers else None
    settings = EvaluationSettings.from_table(table, controllers=controllers, graphs=graphs)
    planned = {ep.key: ep for ep in plan_episodes(settings)}
    stored = {episode_key(r): r for r in read_records(args.source) if episode_key(r) in planned}
    if not stored:
        parser.error(f"no record of {args.source} is an episode of this evaluation")
    by_cell = defaultdict(list)
    for key in sorted(stored):
        by_cell[key[2]].append(key)
    rng = np.random.default_rng(args.seed)
    cells = sorted(by_cell)
    chosen = [by_cell[c][int(rng.integers(len(by_cell[c])))] for c in rng.permutation(cells)]
    failures = 0
    for key in chosen[: args.count]:
        new = run_episode(planned[key].config).to_record()
        diff = differences(stored[key], new)
        failures += bool(diff)
        print(f"{'identical' if not diff else 'DIFFERS  '} {key}")
        for line in diff:
            print(f"    {line}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
