"""CPU cost of choosing fig5's weight decays: batched against sequential cross-validation.

``gaitgraph train fit`` spends almost all its CPU in :func:`training.fit.select_weight_decays`
(5 folds × 6 decays × 10 factors = 300 networks of 300 Adam steps, run twice: on all rows
and, nested, on the held-out report's 80 % split). Side by side in one process, on the
shipped mapping ``training/data/mapping_proposed.csv`` with the shipped settings
(``FitConfig()``, the default grid):

1. ``select_weight_decays(batched=True)`` (each factor's 30 networks as one stack) and
   ``batched=False`` (one network at a time), CPU time of this process
   (``time.process_time``) and wall time each; then the largest difference between the
   two cv_loglik tables per factor, whether the chosen decays agree, and the largest
   difference of each to the committed ``training/data/models/fig5.fit.json``.
2. The thread count: the sequential loop on torch's default intra-op threads against one
   thread (what the fit now runs on), with ``--thread-epochs`` steps per network (fewer
   than 300, to keep the slow side short), and whether the two tables are equal.

Run: nice -n 5 .venv/bin/python benchmarks/bench_fit.py [--thread-epochs 30] [--epochs 300]
(the committed table is for 300 epochs; other ``--epochs`` only check that it runs)
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from training.fit import (
    DEFAULT_WEIGHT_DECAY_GRID,
    FitConfig,
    _cv_totals_sequential,
    select_weight_decays,
)
from training.mapping import mapping_path, read_mapping
from training.models import PRESETS, models_dir
from training.torch_threads import one_thread


def _timed(fn):
    cpu, wall = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - cpu, time.perf_counter() - wall


def _max_diff(a: dict, b: dict) -> float:
    return max(abs(a[f][w] - b[f][w]) for f in a for w in a[f])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--thread-epochs", type=int, default=30)
    parser.add_argument("--epochs", type=int, default=FitConfig().epochs, help="a quick look")
    args = parser.parse_args()
    rows = read_mapping(mapping_path("proposed"))
    factory = PRESETS["fig5"].factory(seed=0)
    config = FitConfig(epochs=args.epochs)
    committed = json.loads((Path(models_dir()) / "fig5.fit.json").read_text())
    ref = committed["weight_decay_selection"]
    ref_cv = {f: {float(w): v for w, v in t.items()} for f, t in ref["cv_loglik"].items()}
    print(f"fig5, {len(rows)} rows, {config.folds} folds x {len(DEFAULT_WEIGHT_DECAY_GRID)} "
          f"decays, {config.epochs} epochs; torch {torch.__version__}, "
          f"{torch.get_num_threads()} threads by default")  # fmt: skip

    batched, b_cpu, b_wall = _timed(lambda: select_weight_decays(factory, rows, config=config))
    seq, s_cpu, s_wall = _timed(
        lambda: select_weight_decays(factory, rows, config=config, batched=False)
    )
    print(f"batched:    CPU {b_cpu:7.1f} s  wall {b_wall:7.1f} s")
    print(f"sequential: CPU {s_cpu:7.1f} s  wall {s_wall:7.1f} s")
    print(f"CPU ratio sequential / batched: {s_cpu / b_cpu:.1f}x")
    print("max |difference| of cv_loglik (nats/row), per factor")
    print("factor  batched-sequential  (at the chosen decay)  batched-committed  "
          "sequential-committed  margin of the chosen decay")  # fmt: skip
    for f in seq.cv_loglik:
        one = {f: seq.cv_loglik[f]}
        mine = {f: batched.cv_loglik[f]}
        w = seq.chosen[f]
        ranked = sorted(one[f].values(), reverse=True)
        print(f"{f:6s}  {_max_diff(mine, one):18.2e}  {abs(mine[f][w] - one[f][w]):21.2e}"
              f"  {_max_diff(mine, ref_cv):17.2e}  {_max_diff(one, ref_cv):20.2e}"
              f"  {ranked[0] - ranked[1]:26.2e}")  # fmt: skip
    print(f"chosen decays equal: batched/sequential {batched.chosen == seq.chosen}, "
          f"batched/committed {batched.chosen == ref['chosen']}, "
          f"sequential/committed {seq.chosen == ref['chosen']}")  # fmt: skip

    short = replace(config, epochs=args.thread_epochs)
    order = np.random.default_rng(short.seed).permutation(len(rows))
    folds = np.array_split(order, short.folds)
    trains = [[int(i) for i in order if i not in set(h.tolist())] for h in folds]
    grid = sorted(DEFAULT_WEIGHT_DECAY_GRID)

    def sequential():
        return _cv_totals_sequential(factory, rows, grid, folds, trains, short)

    def single():
        with one_thread():
            return sequential()

    many, m_cpu, m_wall = _timed(sequential)
    one, o_cpu, o_wall = _timed(single)
    print(
        f"sequential, {short.epochs} epochs, {torch.get_num_threads()} threads: "
        f"CPU {m_cpu:.1f} s wall {m_wall:.1f} s"
    )
    print(f"sequential, {short.epochs} epochs, 1 thread: CPU {o_cpu:.1f} s wall {o_wall:.1f} s")
    print(f"CPU ratio: {m_cpu / o_cpu:.1f}x; tables equal: {many == one}")  # fmt: skip


if __name__ == "__main__":
    main()
