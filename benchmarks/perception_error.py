"""The depth camera's E error along real episodes, and its share of episode wall time.

Runs the benchmark's terrain cells (configs/benchmark.toml) with the camera in the loop
on development seeds (``--seed``, default 1000: disjoint from the evaluation's 0), and
for every replan compares E (what the controller saw) with E_true (the ground truth on
the same region, the same cells) at the same base pose. Prints, per family and level,
the median and 90th percentile of |E - E_true| and the camera's share of wall time
(perception time / episode wall time).

Both come from the episode's replans (the loop records ``E`` and ``E_true`` at every
replan). Run (about 1 CPU-minute per 10 episodes):

    nice -n 19 python benchmarks/perception_error.py --controllers baseline,proposed \\
        --repeats 1 --workers 2
    python benchmarks/perception_error.py --cost    # per-call costs of the camera
    python benchmarks/perception_error.py --noise   # E error against depth noise
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import tomllib

from gaitgraph.benchmark_report import terrain_of
from gaitgraph.protocol import EvaluationSettings, plan_episodes
from sim.episodes.runner import Runner
from sim.world.perception import GroundTruthPerception
from sim.world.terrain import make_terrain

ROOT = Path(__file__).resolve().parents[1]


def frame_cost(calls: int = 120) -> None:
    """Median CPU cost (ms) of render, observe, estimate and the ground truth along path 1."""
    import math
    import time

    from sim.world.client import make_client
    from sim.world.kinematics import LegKinematics
    from sim.world.paths import builtin_path
    from sim.world.perception import DepthCameraPerception
    from sim.world.robot import load_robot
    from sim.world.terrain import TerrainConfig

    client, path = make_client(), builtin_path(1)
    config = TerrainConfig(kind="ramp_along_path", obstacle_height_m=0.1, seed=1001)
    terrain = make_terrain(config, path)
    terrain.build(client)
    robot = load_robot(client, base_position=(0, 0, 0.2))
    for joint, angle in zip(robot.joint_indices, LegKinematics().standing_pose(0.2).ravel()):
        client.resetJointState(robot.body_id, joint, float(angle))
    camera, truth = DepthCameraPerception(), GroundTruthPerception(terrain.obstacles)
    body, times = robot.body_id, {"render": [], "observe": [], "estimate": [], "truth": []}
    for k in range(calls):
        x, y = path.point_at(0.05 * k)
        ahead = path.point_at(0.05 * k + 0.05) - path.point_at(0.05 * k)
        pose = (float(x), float(y), math.atan2(ahead[1], ahead[0]))
        orientation = client.getQuaternionFromEuler([0, 0, pose[2]])
        client.resetBasePositionAndOrientation(body, [x, y, 0.2], orientation)
        for name, call, args in (
            ("render", camera.render, (client, body)),
            ("observe", camera.observe, (client, body, pose)),
            ("estimate", camera.estimate, (client, body, pose)),
            ("truth", truth.estimate, (client, body, pose)),
        ):
            # CPU time of this process: on a shared machine, wall time counts preemption
            t0 = time.process_time()
            call(*args)
            times[name].append(time.process_time() - t0)
    for name, values in times.items():
        print(f"{name}: median {1e3 * np.median(values[20:]):.2f} ms CPU")


def noise_sweep(sigmas=(0.0, 0.005, 0.01, 0.02), step_m: float = 0.4) -> None:
    """E error of the fused map with per-pixel depth noise: the robot placed every
    ``step_m`` along paths 1 and 2 on the 0.10 m levels (seed 1002)."""
    import math

    from sim.world.client import make_client
    from sim.world.kinematics import LegKinematics
    from sim.world.paths import builtin_path
    from sim.world.perception import DepthCameraPerception
    from sim.world.robot import load_robot
    from sim.world.terrain import TerrainConfig

    client = make_client()
    for number in (1, 2):
        path = builtin_path(number)
        for family in ("ramp_along_path", "boards"):
            client.resetSimulation()
            config = TerrainConfig(kind=family, obstacle_height_m=0.1, seed=1002)
            terrain = make_terrain(config, path)
            terrain.build(client)
            robot = load_robot(client, base_position=(0, 0, 0.2))
            for joint, angle in zip(
                robot.joint_indices, LegKinematics().standing_pose(0.2).ravel(), strict=True
            ):
                client.resetJointState(robot.body_id, joint, float(angle))
            truth = GroundTruthPerception(terrain.obstacles)
            for sigma in sigmas:
                camera = DepthCameraPerception(depth_noise_m=sigma, seed=5)
                errors, seen, s = [], [], 0.0
                while s < path.length_m - 0.3:
                    x, y = path.point_at(s)
                    ahead = path.point_at(s + 0.05) - path.point_at(s)
                    pose = (float(x), float(y), math.atan2(ahead[1], ahead[0]))
                    orientation = client.getQuaternionFromEuler([0, 0, pose[2]])
                    client.resetBasePositionAndOrientation(robot.body_id, [x, y, 0.2], orientation)
                    e = camera.estimate(client, robot.body_id, pose)
                    errors.append(e - truth.estimate(None, -1, pose))
                    seen.append(camera.last_seen_fraction)
                    s += step_m
                err = 1000 * np.asarray(errors)
                print(f"path {number} {family} sigma {sigma}: median |err| "
                      f"{np.median(np.abs(err)):.1f} mm, mean {np.mean(err):.1f} mm, "
                      f"seen {np.mean(seen):.2f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", default="baseline,proposed")
    parser.add_argument("--paths", default="1,2,3")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cost", action="store_true", help="only the per-call costs")
    parser.add_argument("--noise", action="store_true", help="only the depth-noise sweep")
    args = parser.parse_args()
    if args.cost:
        frame_cost()
        return
    if args.noise:
        noise_sweep()
        return
    with open(ROOT / "configs" / "benchmark.toml", "rb") as fh:
        table = tomllib.load(fh)["evaluate"]
    settings = EvaluationSettings.from_table(
        table,
        controllers=args.controllers.split(","),
        paths=args.paths.split(","),
        repeats=args.repeats,
        seed=args.seed,
        workers=args.workers,
    )
    planned = plan_episodes(settings)
    configs = [ep.config for ep in planned]
    with Runner("process", args.workers) as runner:
        results = runner.map(configs)
    rows: dict[tuple, dict] = {}
    for config, result in zip(configs, results, strict=True):
        cell = rows.setdefault(terrain_of({"terrain": config.label}), {"err": [], "share": []})
        cell["err"] += [abs(r["E"] - r["E_true"]) for r in result.replans]
        cell["share"].append(result.timings["perception_s"] / result.timings["wall_s"])
    print("| family | level (m) | replans | median abs(E - E_true) (mm) | p90 (mm) "
          "| camera share of wall time |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    all_err, all_share = [], []
    for (family, level), cell in sorted(rows.items(), key=lambda kv: (kv[0][0] != "flat", kv[0])):
        err = np.asarray(cell["err"]) * 1000
        all_err += list(err)
        all_share += cell["share"]
        print(f"| {family} | {level:.2f} | {len(err)} | {np.median(err):.1f} | "
              f"{np.quantile(err, 0.9):.1f} | {100 * np.mean(cell['share']):.1f} % |")  # fmt: skip
    print(f"| all | | {len(all_err)} | {np.median(all_err):.1f} | "
          f"{np.quantile(all_err, 0.9):.1f} | {100 * np.mean(all_share):.1f} % |")  # fmt: skip


if __name__ == "__main__":
    main()
