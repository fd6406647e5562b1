"""Compare two results files episode by episode: did a change of the code move any result?

    python benchmarks/compare_records.py OLD NEW [--markdown]

OLD and NEW are results folders or ``episodes.jsonl[.gz]`` files written by ``gaitgraph
evaluate`` with the same protocol (same seeds), e.g. the committed
``docs/results/paper_ground_truth`` and a re-run of ``configs/paper.toml`` with another
checkout's code. Episodes are matched by their key (controller, path, terrain,
condition, seed). Prints one row per cell (controller, terrain, condition, path): mean
crosstrack and successes of each side, how many of its episodes have identical records
(the fields and replans :func:`reproduce_records.differences` compares, among
those both records hold) and how many
identical trajectories; then the first differences of up to five episodes. Exit status
1 if any common episode differs or the two files do not hold the same episodes.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict

import numpy as np
from reproduce_records import differences

from gaitgraph.episode_store import read_records
from gaitgraph.protocol import episode_key


def by_key(source: str) -> dict[tuple, dict]:
    return {episode_key(r): r for r in read_records(source)}


def result_differences(old: dict, new: dict) -> list[str]:
    """Differences in the fields both records hold: a field added to the records since
    OLD was written (e.g. ``energy_J``) is not a change of result."""
    return differences(old, {k: v for k, v in new.items() if k in old})


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", help="results folder or episodes.jsonl[.gz]")
    parser.add_argument("new", help="results folder or episodes.jsonl[.gz]")
    args = parser.parse_args()
    old, new = by_key(args.old), by_key(args.new)
    common = sorted(set(old) & set(new))
    print(f"episodes: old {len(old)}, new {len(new)}, common {len(common)}")
    cells: dict[tuple, list] = defaultdict(list)
    for key in common:
        controller, path, terrain, condition, _ = key
        cells[(controller, terrain, condition, path)].append(key)
    print("| controller | terrain | condition | path | old: crosstrack, success | new | "
          "identical records | identical trajectories |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    changed = []
    for cell, keys in sorted(cells.items()):
        sides = []
        for records in (old, new):
            crosstrack = np.mean([records[k]["crosstrack_mean_m"] for k in keys])
            successes = sum(bool(records[k]["success"]) for k in keys)
            sides.append(f"{crosstrack:.3f} m, {successes}/{len(keys)}")
        diffs = {k: result_differences(old[k], new[k]) for k in keys}
        changed += [(k, d) for k, d in diffs.items() if d]
        same_traj = sum(old[k].get("trajectory") == new[k].get("trajectory") for k in keys)
        print(f"| {' | '.join(cell)} | {sides[0]} | {sides[1]} | "
              f"{sum(not d for d in diffs.values())} | {same_traj} |")  # fmt: skip
    print(f"identical records: {len(common) - len(changed)} of {len(common)}")
    for key, diff in changed[:5]:
        print(f"  {key}: {'; '.join(diff[:3])}")
    return 1 if changed or len(common) != len(old) or len(common) != len(new) else 0


if __name__ == "__main__":
    sys.exit(main())
