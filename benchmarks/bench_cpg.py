"""Benchmark of the CPG's T_P computation (issue 2): 1,000 candidates x 6 oscillators over
a 2 s horizon from one oscillator state, on one core. Goal: <= 10 ms, <= 50 MB.

Prints the median wall and CPU time of several runs of the numba fast path (JIT
compilation excluded: one warm-up call first), the oscillator-steps per second it
integrates, the float64 numpy reference on the same work, the peak memory of the call,
and the cost of one ``CPG.advance(1/240)`` as the simulator calls it.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # one core; set before numba loads

import resource  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from goal_report import peak_memory_mb, record_goal  # noqa: E402

from cpg import (  # noqa: E402
    CPG,
    DEFAULT_DOMAINS,
    PARAM_NAMES,
    CPGConfig,
    GaitParams,
    convergence_times,  # noqa: E402
)
from cpg.dynamics import OscillatorBatch, broadcast_state  # noqa: E402
from cpg.fast import fast_convergence_times  # noqa: E402

N_CANDIDATES = 1000
RUNS = 15
NUMPY_RUNS = 3
SEED = 0
#: T_P's ratio goal: fast path / numpy reference (CPU time). The absolute goal, 10 ms, on
#: the reference machine of 2026-12-16, where the numpy float64 reference of the same call
#: took about 400 ms (docs/cpg.md, "Benchmark": 370-420 ms): 10 / 400 (docs/testing.md)
RATIO_GOAL = 10.0 / 400.0


def main() -> None:
    config = CPGConfig()
    rng = np.random.default_rng(SEED)
    candidates = np.array(
        [[rng.choice(DEFAULT_DOMAINS[n]) for n in PARAM_NAMES] for _ in range(N_CANDIDATES)]
    )
    # the controller's situation: the robot walks a tripod, 0.3 s into its cycle
    state = CPG(GaitParams.for_gait("tripod")).advance(0.3)
    convergence_times(state, candidates[:8])  # JIT compile / load the cache

    walls, cpus = [], []
    for _ in range(RUNS):
        w0, c0 = time.perf_counter(), time.thread_time()
        t_p = convergence_times(state, candidates)
        cpus.append(time.thread_time() - c0)
        walls.append(time.perf_counter() - w0)
    wall, cpu = statistics.median(walls), statistics.median(cpus)

    batch = OscillatorBatch.from_params(candidates, config)
    _, work = fast_convergence_times(
        broadcast_state(state, N_CANDIDATES), batch, "proposed", config, with_work=True
    )
    full = N_CANDIDATES * 6 * (round(config.horizon_s / config.dt_s) + 1)

    _, traced_mb, rss_mb = peak_memory_mb(lambda: convergence_times(state, candidates))
    memory_mb = max(traced_mb, rss_mb)  # the kernel's own arrays are only in the RSS

    # the reference of the ratio goal: the same call on the numpy float64 integrator, timed
    # like the fast path (the thread's CPU time), in this run
    numpy_walls, numpy_cpus = [], []
    for _ in range(NUMPY_RUNS):
        w0, c0 = time.perf_counter(), time.thread_time()
        reference = convergence_times(state, candidates, backend="numpy")
        numpy_cpus.append(time.thread_time() - c0)
        numpy_walls.append(time.perf_counter() - w0)
    numpy_wall, numpy_cpu = statistics.median(numpy_walls), statistics.median(numpy_cpus)

    cpg = CPG(GaitParams.for_gait("tripod"))
    w0 = time.perf_counter()
    for _ in range(240):
        cpg.advance(1.0 / 240.0)
    advance_us = (time.perf_counter() - w0) / 240 * 1e6

    kept = np.isfinite(t_p)
    print(f"T_P of {N_CANDIDATES} candidates x 6 oscillators, horizon {config.horizon_s:g} s,")
    print(f"dt {config.dt_s:.6g} s, dwell {config.dwell_s:g} s, seed {SEED}, numba threads 1")
    print(f"  fast path (numba float32): median wall {wall * 1e3:.2f} ms, CPU {cpu * 1e3:.2f} ms")
    print(
        f"    over {RUNS} runs (min wall {min(walls) * 1e3:.2f} ms, min CPU "
        f"{min(cpus) * 1e3:.2f} ms); goal <= 10 ms"
    )
    print(
        f"  integrated {work / 1e6:.2f} M oscillator-steps ({work / full:.0%} of the "
        f"{full / 1e6:.2f} M without early stopping): {work / cpu / 1e6:.0f} M osc-steps/s"
    )
    print(
        f"  numpy float64 reference: median wall {numpy_wall * 1e3:.0f} ms, CPU "
        f"{numpy_cpu * 1e3:.0f} ms over {NUMPY_RUNS} runs; fast / numpy (CPU) "
        f"{cpu / numpy_cpu:.4f} = 1 / {numpy_cpu / cpu:.0f} (goal <= 1 / {1 / RATIO_GOAL:.0f})"
    )
    agree = np.mean(np.isfinite(reference) == kept)
    both = np.isfinite(reference) & kept
    print(
        f"  converged {kept.sum()} / {N_CANDIDATES}; filter agrees with the reference on "
        f"{agree:.1%}, max |dT_P| {np.abs(reference[both] - t_p[both]).max() * 1e3:.1f} ms"
    )
    print(
        f"  peak memory of one call: {memory_mb:.2f} MB (tracemalloc {traced_mb:.2f} MB, "
        f"RSS growth {rss_mb:.2f} MB); process max RSS "
        f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3:.0f} MB; goal <= 50 MB"
    )
    print(f"  CPG.advance(1/240) for the sim loop: {advance_us:.0f} us per call")
    goal = "T_P for 1,000 candidates x 6 oscillators, 2 s horizon, one core"
    # the thread's CPU time is the work on one core; wall time adds the other users of a
    # shared machine (both printed above; docs/testing.md)
    record_goal(
        f"{goal}: median CPU time of the thread",
        cpu * 1e3,
        "ms",
        10.0,
        "<=",
        reference=numpy_cpu * 1e3,
        reference_name="numpy float64 reference, median CPU",
        ratio_limit=RATIO_GOAL,
    )
    record_goal(f"{goal}: peak memory of the call", memory_mb, "MB", 50.0, "<=")


if __name__ == "__main__":
    main()
