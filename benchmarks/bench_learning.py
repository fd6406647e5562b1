"""Learning alarm's tables from its own samples: KL to the truth against n, and speed
side by side with pgmpy's MaximumLikelihoodEstimator and ExpectationMaximization.

1. For n = 1,000 / 10,000 / 100,000 samples (``pgm.learning.sample_data``, seeded):
   the time to sample, ``fit_mle`` with a Laplace prior (pseudo-count 1), and the exact
   KL(truth ‖ learned) next to the asymptotic expectation (free parameters) / (2n).
2. MLE without prior on 10,000 samples: ours and pgmpy's ``MaximumLikelihoodEstimator``
   (median of 3 each, side by side), and the largest difference between their tables.
3. EM with one hidden variable (``LVFAILURE``'s column removed) on 1,000 samples, ITER
   iterations from the same seeded random start: ours and pgmpy's
   ``ExpectationMaximization`` (one run each), and the largest table difference.
4. EM with 20 % of the entries missing at random on 10,000 samples (pgmpy's EM drops such
   rows, so ours only): iterations, time, KL to the truth against the complete-data MLE's.

Run: .venv/bin/python benchmarks/bench_learning.py
"""

from __future__ import annotations

import statistics
import time
import warnings

import numpy as np
from goal_report import record_goal

from pgm.formats import load_network
from pgm.learning import fit_em, fit_mle, kl_divergence, sample_data
from pgm.learning.em import _start
from pgm.learning.mle import rebuild
from pgm.tables import evaluate

HIDDEN = "LVFAILURE"
ITER = 3


def _median(fn, repeats=3):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def _diff(graph, cpds) -> float:
    by = {c.variable: c for c in cpds}
    worst = 0.0
    for f in graph.factors:
        c = by[f.scope[0]]
        values = np.asarray(c.get_values()).reshape(c.cardinality)
        values = np.transpose(values, [list(c.variables).index(v) for v in f.scope])
        worst = max(worst, float(np.abs(values - np.exp(f.log_potential)).max()))
    return worst


def main() -> None:
    alarm = load_network("alarm")
    free = sum(
        f.log_potential.size - f.log_potential.size // f.log_potential.shape[0]
        for f in alarm.factors
    )
    print(f"alarm: {len(alarm.variables)} variables, {free} free parameters")
    print("| n | sample | fit_mle (α = 1) | KL(truth ‖ learned) | free/(2n) |")
    print("|---|---|---|---|---|")
    kls = {}
    for n in (1_000, 10_000, 100_000):
        t0 = time.perf_counter()
        data = sample_data(alarm, n, seed=n)
        t1 = time.perf_counter()
        fit = fit_mle(alarm, data, pseudo_count=1.0)
        t2 = time.perf_counter()
        kls[n] = kl_divergence(alarm, fit.graph)
        print(
            f"| {n} | {(t1 - t0) * 1e3:.0f} ms | {(t2 - t1) * 1e3:.0f} ms | {kls[n]:.5f} | "
            f"{free / (2 * n):.5f} |"
        )
    record_goal(
        "learning: KL to alarm falls 10x per 10x samples (KL(1e4)/KL(1e5))",
        kls[10_000] / kls[100_000],
        "x",
        5.0,
        ">=",
    )
    try:
        import pandas as pd
        from pgmpy.factors.discrete import TabularCPD

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            from pgmpy.estimators import ExpectationMaximization, MaximumLikelihoodEstimator

        from pgm.interop import to_pgmpy
    except ImportError:
        print("pgmpy not installed: no side-by-side comparison")
        return
    names = list(alarm.variable_names)
    states = {v.name: list(range(v.size)) for v in alarm.variables}
    model = to_pgmpy(alarm)
    structure = type(model)(model.edges())
    structure.add_nodes_from(model.nodes())
    data = sample_data(alarm, 10_000, seed=7)
    frame = pd.DataFrame(data, columns=names)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        theirs, t_theirs = _median(
            lambda: MaximumLikelihoodEstimator(structure, frame, state_names=states).get_parameters(
                n_jobs=1
            )
        )
    ours, t_ours = _median(lambda: fit_mle(alarm, data))
    print("\n| MLE, 10,000 samples | time (median of 3) | largest table difference |")
    print("|---|---|---|")
    print(f"| pgm fit_mle | {t_ours * 1e3:.0f} ms | {_diff(ours.graph, theirs):.1e} |")
    print(f"| pgmpy MaximumLikelihoodEstimator | {t_theirs * 1e3:.0f} ms | |")
    record_goal(
        "learning: fit_mle speed-up over pgmpy MLE (alarm, 10k rows)",
        t_theirs / t_ours,
        "x",
        1.0,
        ">=",
    )

    small = sample_data(alarm, 1_000, seed=8)
    hidden = small.astype(float)
    hidden[:, names.index(HIDDEN)] = np.nan
    t0 = time.perf_counter()
    em = fit_em(alarm, hidden, max_iter=ITER, tol=1e-300, seed=3)
    t_em = time.perf_counter() - t0
    start = rebuild(alarm, _start(alarm, evaluate(alarm, None), "bayesian", "random", 3))
    init = {}
    for c in to_pgmpy(start).get_cpds():
        init[c.variable] = TabularCPD(
            c.variable,
            c.variable_card,
            c.get_values(),
            evidence=c.variables[1:] or None,
            evidence_card=list(c.cardinality[1:]) or None,
            state_names={v: states[v] for v in c.variables},
        )
    latent = type(model)(model.edges())
    latent.add_nodes_from(model.nodes())
    latent.latents = {HIDDEN}
    seen = {k: v for k, v in states.items() if k != HIDDEN}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        cpds = ExpectationMaximization(
            latent, pd.DataFrame(small, columns=names).drop(columns=[HIDDEN]), state_names=seen
        ).get_parameters(
            latent_card={HIDDEN: 2}, max_iter=ITER, atol=0.0, init_cpds=init, show_progress=False
        )
        t_pgmpy_em = time.perf_counter() - t0
    print(
        f"\n| EM, {HIDDEN} hidden, 1,000 samples, {ITER} iterations | time | "
        f"largest table difference |"
    )
    print("|---|---|---|")
    print(f"| pgm fit_em | {t_em * 1e3:.0f} ms | {_diff(em.graph, cpds):.1e} |")
    print(f"| pgmpy ExpectationMaximization | {t_pgmpy_em * 1e3:.0f} ms | |")
    record_goal(
        "learning: fit_em speed-up over pgmpy EM (alarm, 1 hidden, 1k rows)",
        t_pgmpy_em / t_em,
        "x",
        1.0,
        ">=",
    )

    missing = data.astype(float)
    missing[np.random.default_rng(0).random(missing.shape) < 0.2] = np.nan
    t0 = time.perf_counter()
    fit = fit_em(alarm, missing, pseudo_count=1.0, max_iter=100, tol=1e-6, init="uniform")
    t_miss = time.perf_counter() - t0
    complete = fit_mle(alarm, data, pseudo_count=1.0)
    print(
        f"\nEM, 20 % missing at random, 10,000 samples: {fit.iterations} iterations "
        f"(converged: {fit.converged}) in {t_miss:.2f} s; KL to the truth "
        f"{kl_divergence(alarm, fit.graph):.5f} (complete-data MLE: "
        f"{kl_divergence(alarm, complete.graph):.5f})"
    )


if __name__ == "__main__":
    main()
