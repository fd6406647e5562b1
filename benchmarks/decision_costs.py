"""Where the wall time of an episode's decisions goes, outside the physics steps.

    python benchmarks/decision_costs.py [--episodes 5]

The episode of ``bench_sim.py`` (baseline, path 1, the paper's ramp, ground-truth E),
run ``--episodes`` times after one warm-up, with each piece of ``env.step`` timed by a
wrapper: ``World.run`` (the physics steps with the per-step control, ticks included),
``env.tick`` (20 Hz: trajectory row, checks), ``env._observe`` (perception and E),
``_apply`` (the first decision's start includes the placed robot's settle, 60 physics
steps), the decision record (T_P of the executed gait), the observation, the reward and
the controller's ``act``. Prints ms per decision. The wrappers add about 1 µs per call;
not part of ``make bench`` (it records no goal), used for docs/env.md "Speed".
"""

from __future__ import annotations

import argparse
import functools
import time
from collections import defaultdict

from bench_sim import full_loop

import sim.episodes.env as env_module
import sim.episodes.env_step as env_step
from sim.control.controllers import BaselineController
from sim.episodes.scene import World


def _timed(owner, name: str, label: str, totals: dict, calls: dict) -> None:
    function = getattr(owner, name)

    @functools.wraps(function)
    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            totals[label] += time.perf_counter() - start
            calls[label] += 1

    setattr(owner, name, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=5)
    args = parser.parse_args()
    totals: dict[str, float] = defaultdict(float)
    calls: dict[str, int] = defaultdict(int)
    env_class = env_module.PathFollowingEnv
    for owner, name, label in [
        (env_class, "step", "env.step, in all"),
        (World, "run", "World.run: physics steps + control + ticks"),
        (env_class, "tick", "env.tick (in World.run)"),
        (env_class, "_observe", "perception and E"),
        (env_step, "_apply", "start (settle) or switch the gait"),
        (env_step, "_decision_record", "decision record (T_P)"),
        (env_class, "_observation", "observation"),
        (env_step, "_reward", "reward"),
        (BaselineController, "act", "controller act (pure pursuit)"),
    ]:
        _timed(owner, name, label, totals, calls)
    full_loop()  # warm-up: compiled kernels, caches
    totals.clear()
    calls.clear()
    for seed in range(args.episodes):
        full_loop(seed=seed)
    decisions = calls["env.step, in all"]
    print(f"{args.episodes} episodes, {decisions} decisions; wall ms per decision:")
    for label in sorted(totals, key=lambda k: -totals[k]):
        print(f"  {label:45s} {totals[label] * 1e3 / decisions:8.3f}  ({calls[label]} calls)")


if __name__ == "__main__":
    main()
