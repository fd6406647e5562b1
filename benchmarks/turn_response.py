"""Walked curvature of a trained graph's top candidates for each (E, B).

A measurement, not a benchmark of speed: for E in {0, 0.05, 0.1} m and B in
{0, 0.2, 0.4, 0.7, 1} 1/m, the top-k assignments of the graph (exact inference) are
each run on flat ground from their own limit cycle for 8 s (``sim.episodes.rollout.run_rollout``)
and the curvature they walk is the yaw change over the distance travelled after the
first 2 s (1/m, > 0 = left). A graph whose answer follows B walks curvatures that grow
with B; see docs/training.md, "Regularisation".

    python benchmarks/turn_response.py [--graph SPEC.json] [--formulation proposed] [--top-k 4]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

ENVIRONMENTS_M = (0.0, 0.05, 0.1)
CURVATURES_PER_M = (0.0, 0.2, 0.4, 0.7, 1.0)


def walked_curvature(job: tuple) -> float:
    """Curvature (1/m) walked by ``params`` on flat ground, transient dropped."""
    from sim.episodes.rollout import RolloutConfig, run_rollout

    params, formulation = job
    result = run_rollout(RolloutConfig(params=params, formulation=formulation, duration_s=8.0))
    t, xy, yaw = (
        result.trajectory[:, 0],
        result.trajectory[:, 1:3],
        np.unwrap(result.trajectory[:, 3]),
    )
    start = int(np.searchsorted(t, 2.0))
    distance = float(np.sum(np.linalg.norm(np.diff(xy[start:], axis=0), axis=1)))
    return float((yaw[-1] - yaw[start]) / max(distance, 1e-6))


def main() -> None:
    from cpg import GaitParams
    from pgm.infer import infer
    from pgm.spec import load_graph
    from training.models import pretrained_path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--graph", default=None, help="spec file (default: the shipped fig5)")
    parser.add_argument("--formulation", default="proposed", choices=("proposed", "legacy"))
    parser.add_argument("--top-k", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    graph = load_graph(args.graph or str(pretrained_path("fig5")))
    cells, jobs = [], []
    for e in ENVIRONMENTS_M:
        for b in CURVATURES_PER_M:
            result = infer(graph, {"E": e, "B": b}, args.top_k, "exact")
            for assignment in result.assignments:
                values = {"d": 2.0, **{k: float(v) for k, v in assignment.items()}}
                jobs.append((GaitParams.from_assignment(values), args.formulation))
            cells.append((e, b, len(result.assignments)))
    with ProcessPoolExecutor(args.workers) as pool:
        curvatures = list(pool.map(walked_curvature, jobs))
    print("E (m)  B (1/m)  walked curvature of the top candidates, best first (1/m)")
    i = 0
    for e, b, n in cells:
        walked = " ".join(f"{k:+.2f}" for k in curvatures[i : i + n])
        print(f"{e:5.3f}  {b:7.2f}  {walked}")
        i += n


if __name__ == "__main__":
    main()
