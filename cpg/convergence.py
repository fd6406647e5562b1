"""Stable-state test, convergence time T_P, the horizon filter and the score s(P) (SPEC §4).

Stable state: every leg within ``|1 - H_i| <= eps_h`` of its cycle and every phase error
``|wrap(theta_i - theta_1 - k_i)| <= eps_theta``. T_P is the first time (s) from the
current oscillator state at which the stable state holds and then keeps holding for
``config.dwell_s`` (tested at t = 0 and after every integrator step; with dwell_s = 0
this is the literal "first time it holds", which for d = 8 often catches a passing
zero of the phase error, see docs/cpg.md). Candidates with no T_P <= horizon get
``inf``, as do candidates that diverge (NaN, blow-up).

The stable-state test and the float64 reference integrator live in :mod:`cpg.stability`,
the registry of integrators in :mod:`cpg.integrators` (both re-exported here).
Backends, chosen by name: ``numpy`` (float64 reference, both formulations), ``numba``
(float32 SIMD kernel over candidates, proposed only, see :mod:`cpg.fast`) and ``numba64``
(float64 compiled, one candidate at a time, both formulations, see :mod:`cpg.stepper`);
``auto`` takes ``numba`` for the proposed formulation and ``numba64`` for the legacy one.
"""

from __future__ import annotations

import math

import numpy as np

from cpg.config import CPGConfig, check_formulation
from cpg.dynamics import OscillatorBatch, broadcast_state
from cpg.integrators import CONVERGENCE_INTEGRATORS
from cpg.stability import stability_steps, stable_mask

__all__ = [
    "CONVERGENCE_INTEGRATORS",
    "candidate_scores",
    "convergence_times",
    "stability_steps",
    "horizon_filter",
    "is_stable",
    "stable_mask",
]


def is_stable(state: np.ndarray, params, config: CPGConfig = CPGConfig()) -> bool:  # noqa: B008
    """The stable-state test for one (6, 2) state under one parameter set."""
    batch = OscillatorBatch.from_params(params, config)
    if len(batch) != 1:
        raise ValueError(f"params must be one parameter set, got {len(batch)}")
    return bool(stable_mask(broadcast_state(state, 1), batch, config)[0])


def convergence_times(
    state: np.ndarray,
    candidates,
    formulation: str = "proposed",
    config: CPGConfig = CPGConfig(),  # noqa: B008 - frozen dataclass, immutable default
    *,
    backend: str = "auto",
) -> np.ndarray:
    """T_P in s for N candidates from one oscillator state.

    ``state`` (6, 2) m (or (N, 6, 2)); ``candidates`` (N, 10) in PARAM_NAMES order or a
    sequence of GaitParams. Returns (N,) float64; ``inf`` where the candidate does not
    reach the stable state within ``config.horizon_s`` or diverges.
    """
    check_formulation(formulation)
    if backend == "auto":
        backend = "numba" if formulation == "proposed" else "numba64"
    if backend not in CONVERGENCE_INTEGRATORS:
        raise ValueError(
            f"backend must be one of {sorted(CONVERGENCE_INTEGRATORS)} or 'auto', got {backend!r}"
        )
    batch = (
        candidates
        if isinstance(candidates, OscillatorBatch)
        else OscillatorBatch.from_params(candidates, config)
    )
    if len(batch) == 0:
        return np.zeros(0)
    z = broadcast_state(state, len(batch))
    return CONVERGENCE_INTEGRATORS[backend](z, batch, formulation, config)


def horizon_filter(t_p: np.ndarray, horizon_s: float = 2.0) -> np.ndarray:
    """(N,) bool: the candidates kept, those with a finite T_P <= horizon_s."""
    t_p = np.asarray(t_p, dtype=np.float64)
    return np.isfinite(t_p) & (t_p <= horizon_s)


def candidate_scores(
    probs: np.ndarray,
    t_p: np.ndarray,
    *,
    prob_weight: float = 1.0,
    time_weight: float = 0.1,
    horizon_s: float = 2.0,
) -> np.ndarray:
    """s(P) = prob_weight * p(P) + time_weight * (horizon_s - T_P); -inf where filtered out.

    ``probs`` (N,) non-negative probabilities (renormalised over the candidate set);
    ``t_p`` (N,) convergence times in s.
    """
    probs = np.asarray(probs, dtype=np.float64)
    t_p = np.asarray(t_p, dtype=np.float64)
    if probs.ndim != 1 or probs.shape != t_p.shape:
        raise ValueError(
            f"probs and t_p must be 1-D of one length, got shapes {probs.shape}, {t_p.shape}"
        )
    if not np.all(np.isfinite(probs)) or np.any(probs < 0.0):
        raise ValueError("probs must be finite and >= 0")
    for name, value in (("prob_weight", prob_weight), ("time_weight", time_weight)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if not math.isfinite(horizon_s) or horizon_s <= 0.0:
        raise ValueError(f"horizon_s must be > 0 s, got {horizon_s!r}")
    total = probs.sum()
    p = probs / total if total > 0.0 else np.full_like(probs, 1.0 / max(len(probs), 1))
    kept = horizon_filter(t_p, horizon_s)
    scores = np.full(probs.shape, -np.inf)
    scores[kept] = prob_weight * p[kept] + time_weight * (horizon_s - t_p[kept])
    return scores
