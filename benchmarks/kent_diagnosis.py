"""Why our Kent et al. fails on flat ground: its turn response and its approach to the end.

A measurement (issue 19 §2, docs/results.md "Kent et al. on flat ground"), in three parts:

1. **Turn response of the controller**: for B on a grid of 0-1 1/m at E = 0, the
   kent2021 graph's MAP (what the controller executes) and the fig5 graph's MAP are each
   walked on flat ground from their own limit cycle for 8 s on the formulation their
   controller runs, and the curvature walked after the first 2 s is reported (1/m).
2. **The same parameters on both formulations**: Kent's MAP gait at E = 0, B = 0.4 with
   the left step a1 swept over its domain (a2 = 0.15 m), walked on the legacy and on the
   proposed CPG: whether the legacy formulation itself expresses less turn.
3. **The approach to the end** (from a results folder's records): per controller, path
   and terrain, the failures by reason and the closest the base came to the path's end
   (m), and how many failures came within 0.5 m of it.

    python benchmarks/kent_diagnosis.py [--records docs/results/paper] [--workers 2]
"""

from __future__ import annotations

import argparse
import collections
from concurrent.futures import ProcessPoolExecutor

import numpy as np

CURVATURES_PER_M = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
STEP_WIDTHS_M = (0.05, 0.075, 0.1, 0.125, 0.15)


def walked_curvature(job: tuple) -> float:
    """Curvature (1/m) walked by ``params`` on flat ground, the first 2 s dropped."""
    from sim.episodes.rollout import RolloutConfig, run_rollout

    params, formulation = job
    result = run_rollout(RolloutConfig(params=params, formulation=formulation, duration_s=8.0))
    t, xy = result.trajectory[:, 0], result.trajectory[:, 1:3]
    yaw = np.unwrap(result.trajectory[:, 3])
    start = int(np.searchsorted(t, 2.0))
    distance = float(np.sum(np.linalg.norm(np.diff(xy[start:], axis=0), axis=1)))
    return float((yaw[-1] - yaw[start]) / max(distance, 1e-6))


def _map_params(graph, e: float, b: float):
    from cpg import GaitParams
    from pgm.infer import infer

    assignment = infer(graph, {"E": e, "B": b}, 1, "exact").assignments[0]
    return GaitParams.from_assignment({"d": 2.0, **{k: float(v) for k, v in assignment.items()}})


def approach_table(records) -> list[str]:
    cells = collections.defaultdict(list)
    for rec in records:
        end = np.asarray(rec["path_xy"])[-1]
        traj = np.asarray(rec["trajectory"])
        closest = float(np.min(np.hypot(traj[:, 1] - end[0], traj[:, 2] - end[1])))
        cells[(rec["controller"], rec["terrain"], str(rec["path"]))].append(
            (bool(rec["success"]), rec["failure_reason"], closest)
        )
    lines = [
        "| controller | terrain | path | episodes | failures (reasons) | closest to the end "
        "of the failures (m) | failures within 0.5 m |",
        "|---|---|---|---|---|---|---|",
    ]
    for (controller, terrain, path), rows in sorted(cells.items()):
        fails = [r for r in rows if not r[0]]
        reasons = collections.Counter(str(r[1]) for r in fails)
        closest = sorted(r[2] for r in fails)
        near = sum(c <= 0.5 for c in closest)
        shown = ", ".join(f"{c:.2f}" for c in closest) if closest else "–"
        why = ", ".join(f"{k} {v}" for k, v in reasons.items()) if reasons else "–"
        lines.append(
            f"| {controller} | {terrain} | {path} | {len(rows)} | {len(fails)} ({why}) | "
            f"{shown} | {near} |"
        )
    return lines


def main() -> None:
    from cpg import GaitParams
    from pgm.spec import load_graph
    from training.models import pretrained_path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", default=None, help="a results folder (part 3)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    kent = load_graph(str(pretrained_path("kent2021")))
    fig5 = load_graph(str(pretrained_path("fig5")))
    jobs, labels = [], []
    for b in CURVATURES_PER_M:
        k, p = _map_params(kent, 0.0, b), _map_params(fig5, 0.0, b)
        jobs += [(k, "legacy"), (p, "proposed")]
        labels.append((b, k, p))
    base = _map_params(kent, 0.0, 0.4).as_assignment()
    sweep = []
    for a1 in STEP_WIDTHS_M:
        params = GaitParams.from_assignment({**base, "a1": a1, "a2": 0.15})
        jobs += [(params, "legacy"), (params, "proposed")]
        sweep.append(a1)
    with ProcessPoolExecutor(args.workers) as pool:
        walked = list(pool.map(walked_curvature, jobs))

    print("## 1. Turn response at E = 0 (MAP of each controller's graph, walked 1/m)\n")
    print("| B (1/m) | kent2021 MAP a1/a2 (m) | walked, legacy CPG | fig5 MAP a1/a2 (m) "
          "| walked, proposed CPG |")  # fmt: skip
    print("|---|---|---|---|---|")
    for i, (b, k, p) in enumerate(labels):
        print(
            f"| {b:.1f} | {k.a1:.3f} / {k.a2:.3f} | {walked[2 * i]:+.2f} | "
            f"{p.a1:.3f} / {p.a2:.3f} | {walked[2 * i + 1]:+.2f} |"
        )
    offset = 2 * len(labels)
    print("\n## 2. Kent's MAP gait (E = 0, B = 0.4) with a1 swept, a2 = 0.15 m (walked 1/m)\n")
    print("| a1 (m) | legacy CPG | proposed CPG |")
    print("|---|---|---|")
    for j, a1 in enumerate(sweep):
        print(f"| {a1:.3f} | {walked[offset + 2 * j]:+.2f} | {walked[offset + 2 * j + 1]:+.2f} |")
    if args.records:
        from gaitgraph.episode_store import read_records

        print(f"\n## 3. The approach to the end ({args.records})\n")
        print("\n".join(approach_table(read_records(args.records))))


if __name__ == "__main__":
    main()
