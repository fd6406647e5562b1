"""Closed-loop budgets (SPEC §9): one inference step of the proposed controller
(networks + beam search + T_P filter + score) and the controller's share of an episode.

    .venv/bin/python benchmarks/bench_controller.py

Uses the shipped trained models (training/data/models); prints a note and uses seeded
untrained presets when they are missing. Goals: whole inference step <= 5 ms; the
controller's share of an episode's wall time <= 10 % (printed), and the depth camera +
elevation map's share of an episode's wall time <= 10 % (the proposed controller, path 1,
non-flat terrain, ``perception = "depth_camera"``).
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def _graph_files(tmp: str) -> dict[str, str]:
    from cpg import DEFAULT_DOMAINS
    from pgm.presets import fig5_graph, kent2021_graph
    from pgm.spec import save_graph
    from training.models import pretrained_path

    files = {}
    for controller, preset, build in (
        ("proposed", "fig5", fig5_graph),
        ("kent2021", "kent2021", kent2021_graph),
    ):
        path = pretrained_path(preset)
        if not path.is_file():
            print(f"note: no trained {preset} model; using seeded untrained networks")
            path = os.path.join(tmp, f"{preset}.json")
            save_graph(build({k: list(v) for k, v in DEFAULT_DOMAINS.items()}), path)
        files[controller] = str(path)
    return files


def main() -> None:
    import numpy as np
    import torch
    from goal_report import record_goal

    from cpg import GaitParams
    from sim.control.controllers import Observation, make_controller
    from sim.episodes.rollout import EpisodeConfig, run_episode
    from sim.world.paths import builtin_path
    from sim.world.terrain import TerrainConfig

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        files = _graph_files(tmp)
        ctrl = make_controller("proposed", {"graph_file": files["proposed"]})
        rng = np.random.default_rng(0)
        running = GaitParams.for_gait("tripod", a1=0.1, a2=0.1, b=0.1, h=0.2)
        obs = [
            Observation(1.0, (0, 0, 0), float(rng.uniform(0, 0.1)), float(rng.uniform(-1, 1)),
                        rng.uniform(-0.12, 0.12, size=(6, 2)), running, "proposed")
            for _ in range(60)
        ]  # fmt: skip
        ctrl.act(obs[0])  # compile / warm caches
        times = []
        for o in obs:
            t0 = time.perf_counter()
            ctrl.act(o)
            times.append((time.perf_counter() - t0) * 1e3)
        print(
            f"proposed inference step (fig5 networks + beam-16 top-4 + T_P filter + s(P)): "
            f"median {statistics.median(times):.2f} ms, p90 {np.percentile(times, 90):.2f} ms "
            "(goal <= 5 ms)"
        )
        record_goal(
            "whole inference step (factor networks + search + filter): median",
            statistics.median(times),
            "ms",
            5.0,
            "<=",
        )
        for name in ("proposed", "kent2021"):
            cfg = EpisodeConfig(
                path=builtin_path(1),
                controller=name,
                controller_options={"graph_file": files[name]},
                terrain=TerrainConfig(kind="ramp_along_path"),
                terrain_label="nonflat",
                seed=1,
            )
            result = run_episode(cfg)
            t = result.timings
            share = (t["controller_s"] + t.get("convergence_s", 0.0)) / t["wall_s"]
            print(
                f"{name}: episode path 1 non-flat, {t['sim_s']:.1f} s simulated in "
                f"{t['wall_s']:.2f} s ({t['real_time_factor']:.1f}x real time); controller "
                f"{1e3 * t['controller_s'] / max(1, len(result.replans)):.2f} ms per replan, "
                f"share of wall time {100 * share:.1f} % (goal <= 10 %)"
            )
        depth = run_episode(
            EpisodeConfig(
                path=builtin_path(1),
                controller="proposed",
                controller_options={"graph_file": files["proposed"]},
                terrain=TerrainConfig(kind="ramp_along_path"),
                terrain_label="nonflat",
                perception="depth_camera",
                seed=1,
            )
        ).timings
        depth_share = 100 * depth["perception_s"] / depth["wall_s"]
        print(
            f"proposed with the depth camera + elevation map: perception "
            f"{depth['perception_s']:.2f} s of {depth['wall_s']:.2f} s wall "
            f"({depth_share:.1f} %, goal <= 10 %)"
        )
        record_goal(
            "depth camera + elevation map in the loop: share of episode wall time",
            depth_share,
            "%",
            10.0,
            "<=",
        )


if __name__ == "__main__":
    main()
