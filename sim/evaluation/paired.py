"""Paired comparisons of two controller variants run on the same episodes (SPEC §6.13).

Two variants A (the reference) and B are run on the same (path, terrain, seed) triples,
so their episodes come in pairs; every effect is B − A and is judged on the pairs, which
removes the variation between seeds and terrains from the comparison.

**Success** (a bool per episode). Of n pairs, a succeed in both, b only with A
(``only_a``), c only with B (``only_b``), d in neither.

* Difference of the paired proportions: Δ = p_B − p_A = (c − b) / n.
* **McNemar's exact test** of H0: P(A only) = P(B only). Under H0 and given the m = b + c
  discordant pairs, b ~ Binomial(m, 1/2), so the two-sided exact p-value is
  p = min(1, 2 · Σ_{i=0}^{min(b, c)} C(m, i) / 2^m)  (p = 1 when m = 0). For the symmetric
  null this doubling equals the "probabilities no larger than the observed one" rule of
  ``scipy.stats.binomtest``.
* **Newcombe's paired interval** for Δ (Newcombe 1998, "method 10"): with the Wilson
  intervals [l_A, u_A] of p_A and [l_B, u_B] of p_B (:func:`~sim.evaluation.intervals.wilson`)
  and the correlation φ of the pair table,
  low  = Δ − sqrt((p_B − l_B)² − 2φ(p_B − l_B)(u_A − p_A) + (u_A − p_A)²),
  high = Δ + sqrt((u_B − p_B)² − 2φ(u_B − p_B)(p_A − l_A) + (p_A − l_A)²),
  where φ = C / sqrt((a+b)(c+d)(a+c)(b+d)) with Newcombe's continuity correction of the
  numerator ad − bc: C = ad − bc − n/2 if ad − bc > n/2, C = 0 if 0 ≤ ad − bc ≤ n/2,
  C = ad − bc if it is negative; φ = 0 when a margin is empty. It stays inside [−1, 1]
  and is not empty when b = c = 0, unlike the Wald interval.

**Continuous metrics** (crosstrack in m, cost of transport; None/NaN = undefined). Only
pairs where both values are defined count; d_i = B_i − A_i.

* Mean difference d̄ with a **paired percentile bootstrap** interval: the 2.5 % and
  97.5 % quantiles of the means of R resamples of the n differences drawn with
  replacement (pairs are resampled, not the two variants separately).
* p-value by a **paired sign-flip (permutation) test** of H0: within a pair the labels A
  and B are exchangeable (each d_i is as likely −d_i). The statistic is T = |Σ d_i|;
  p = P(|Σ ε_i d_i| ≥ T) over the 2^n equally likely sign vectors ε ∈ {−1, 1}^n. Up to
  ``exact_up_to`` (16) non-zero differences every sign vector is enumerated; beyond, the
  distribution of Σ ε_i k_i is convolved exactly (the shift algorithm) with the |d_i|
  rounded to integers k_i on a grid of max|d| / 2000, so the p-value is exact up to that
  rounding, needs no seed and can be as small as 2^−n — a Monte Carlo p-value cannot go
  below 1/(R + 1), which Holm's factor m would turn into "not significant" for any
  effect in a family of a few hundred tests. We use this test rather than a p-value read
  off the bootstrap because it is exact in small samples, as Holm's correction needs;
  the interval and the test can therefore disagree at the margin, and significance is
  decided by the adjusted p-value alone.

**Seeds.** The bootstrap is seeded by :func:`pair_seed` of the pair keys (sorted), so the
same records give the same interval in every table, whatever the table's name.

**Holm's step-down correction** of m p-values: sort them p_(1) ≤ … ≤ p_(m); the adjusted
p̃_(i) = max_{j ≤ i} min(1, (m − j + 1) · p_(j)). Rejecting where p̃ < α controls the
family-wise error rate at α under any dependence between the tests. NaN p-values (no
pairs) are left NaN and not counted in m.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from sim.evaluation.intervals import Interval, wilson

__all__ = [
    "PairedMetric",
    "PairedSuccess",
    "holm",
    "mcnemar_exact",
    "newcombe_paired",
    "pair_seed",
    "paired_bootstrap",
    "paired_metric",
    "paired_success",
    "sign_flip_p",
]

_RESAMPLES = 10_000
_EXACT_UP_TO = 16  # 2^16 sign vectors: exact enumeration stays a few ms
_GRID_STEPS = 2000  # |d| rounded to 0.05 % of the largest difference
_MIN_GRID_STEPS = 200


def _count(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name}: expected an int >= 0, got {value!r}")
    return int(value)


def _level(level: float) -> float:
    if not (isinstance(level, float) and 0.0 < level < 1.0):
        raise ValueError(f"level: expected a float in (0, 1), got {level!r}")
    return level


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value from the discordant pair counts b and c."""
    b, c = _count("only_a", only_a), _count("only_b", only_b)
    m = b + c
    if m == 0:
        return 1.0
    # exact in integers: 2 · Σ_{i <= min(b, c)} C(m, i) / 2^m
    tail = sum(math.comb(m, i) for i in range(min(b, c) + 1))
    return min(1.0, 2 * tail / 2**m)


def _phi(both: int, only_a: int, only_b: int, neither: int) -> float:
    """Newcombe's continuity-corrected correlation of the pair table (module docstring)."""
    a, b, c, d = both, only_a, only_b, neither
    margins = float(a + b) * float(c + d) * float(a + c) * float(b + d)
    if margins == 0.0:
        return 0.0
    n = a + b + c + d
    cross = float(a * d - b * c)
    if cross > n / 2:
        corrected = cross - n / 2
    elif cross >= 0:
        corrected = 0.0
    else:
        corrected = cross
    return corrected / math.sqrt(margins)


def newcombe_paired(
    both: int, only_a: int, only_b: int, neither: int, level: float = 0.95
) -> Interval:
    """Δ = p_B − p_A of paired proportions with Newcombe's interval: (Δ, low, high).

    ``both``/``only_a``/``only_b``/``neither`` count the pairs in which both, only A, only
    B or neither succeeded. No pairs gives NaNs.
    """
    a, b = _count("both", both), _count("only_a", only_a)
    c, d = _count("only_b", only_b), _count("neither", neither)
    _level(level)
    n = a + b + c + d
    if n == 0:
        return Interval(math.nan, math.nan, math.nan)
    p_a, l_a, u_a = wilson(a + b, n, level)
    p_b, l_b, u_b = wilson(a + c, n, level)
    phi = _phi(a, b, c, d)
    delta = p_b - p_a
    lower = math.sqrt(
        max(0.0, (p_b - l_b) ** 2 - 2 * phi * (p_b - l_b) * (u_a - p_a) + (u_a - p_a) ** 2)
    )
    upper = math.sqrt(
        max(0.0, (u_b - p_b) ** 2 - 2 * phi * (u_b - p_b) * (p_a - l_a) + (p_a - l_a) ** 2)
    )
    return Interval(delta, max(-1.0, delta - lower), min(1.0, delta + upper))


def pair_seed(keys: Iterable) -> int:
    """A seed (int in [0, 2^63)) from a set of pair keys: the same set, in any order,
    gives the same seed in every process (SHA-256 of the sorted ``repr`` of the keys)."""
    text = "\n".join(sorted(repr(tuple(k) if isinstance(k, list) else k) for k in keys))
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") >> 1


def _defined_pairs(a, b) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) values over the pairs where both are defined (None/NaN/inf = undefined)."""
    xa = np.array([np.nan if v is None else v for v in a], dtype=float).reshape(-1)
    xb = np.array([np.nan if v is None else v for v in b], dtype=float).reshape(-1)
    if xa.shape != xb.shape:
        raise ValueError(f"a and b: expected one value per pair each, got {xa.size} and {xb.size}")
    both = np.isfinite(xa) & np.isfinite(xb)
    return xa[both], xb[both]


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an int >= 0, got {seed!r}")
    return int(seed)


def _check_resamples(resamples) -> int:
    if isinstance(resamples, bool) or not isinstance(resamples, int) or resamples < 100:
        raise ValueError(f"resamples: expected an int >= 100, got {resamples!r}")
    return resamples


def paired_bootstrap(a, b, seed: int, level: float = 0.95, resamples: int = _RESAMPLES) -> Interval:
    """Mean of B − A over the pairs where both are defined, with its paired
    percentile-bootstrap interval: (mean, low, high); no such pair gives NaNs."""
    _check_seed(seed)
    _check_resamples(resamples)
    _level(level)
    xa, xb = _defined_pairs(a, b)
    diff = xb - xa
    if diff.size == 0:
        return Interval(math.nan, math.nan, math.nan)
    rng = np.random.default_rng([seed, 0])
    means = diff[rng.integers(0, diff.size, size=(resamples, diff.size))].mean(axis=1)
    alpha = (1 - level) / 2
    low, high = np.quantile(means, [alpha, 1 - alpha])
    return Interval(float(diff.mean()), float(low), float(high))


def _grid_tail(d: np.ndarray, steps: int) -> float:
    """P(|Σ ε_i k_i| >= |Σ sign(d_i) k_i|), k_i = |d_i| on a grid of max|d| / steps, by
    convolving the n two-point distributions (the shift algorithm; exact on the grid)."""
    k = np.rint(np.abs(d) * (steps / np.abs(d).max())).astype(np.int64)
    keep = k > 0  # below half a grid step: as good as a zero difference
    k, sign = k[keep], np.sign(d[keep]).astype(np.int64)
    observed, total = abs(int(np.sum(sign * k))), int(k.sum())
    dist = np.zeros(2 * total + 1)  # index = sum + total
    dist[total] = 1.0
    for step in k:
        shifted = np.zeros_like(dist)
        shifted[step:] += 0.5 * dist[:-step]
        shifted[:-step] += 0.5 * dist[step:]
        dist = shifted
    sums = np.abs(np.arange(-total, total + 1))
    return float(min(1.0, dist[sums >= observed].sum()))


def sign_flip_p(
    differences, exact_up_to: int = _EXACT_UP_TO, grid_steps: int = _GRID_STEPS
) -> float:
    """Two-sided p-value of the paired sign-flip test of the differences (module
    docstring): all 2^n sign vectors enumerated up to ``exact_up_to`` non-zero
    differences, else the exact distribution of the differences on a grid of
    max|d| / ``grid_steps`` (fewer steps for large n, to bound the work). NaN for no
    differences, 1 when every difference is 0."""
    d = np.asarray(differences, dtype=float).reshape(-1)
    if not np.all(np.isfinite(d)):
        raise ValueError("differences: expected finite values")
    if d.size == 0:
        return math.nan
    d = d[d != 0.0]  # a zero difference is the same under either sign
    if d.size == 0:
        return 1.0
    if d.size > exact_up_to:
        # the convolution costs about 2 n² · steps; keep it under ~4e7 operations
        steps = max(_MIN_GRID_STEPS, min(grid_steps, int(2e7 / d.size**2)))
        return _grid_tail(d, steps)
    observed = abs(d.sum())
    tol = 1e-9 * np.abs(d).sum()  # sums equal to the observed one up to rounding count
    bits = (np.arange(2**d.size)[:, None] >> np.arange(d.size)) & 1
    sums = (1 - 2 * bits) @ d
    return float(np.mean(np.abs(sums) >= observed - tol))


def holm(p_values: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values, in the input order (NaN stays NaN)."""
    p = np.asarray(p_values, dtype=float).reshape(-1)
    defined = np.isfinite(p)
    if np.any((p[defined] < 0) | (p[defined] > 1)):
        raise ValueError("p_values: expected values in [0, 1] (or NaN)")
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(defined)
    order = idx[np.argsort(p[idx], kind="stable")]
    m = len(order)
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(scaled)
    return out


@dataclass(frozen=True)
class PairedSuccess:
    """Paired success of A and B: counts, rates, Δ = p_B − p_A with Newcombe's 95 %
    interval and McNemar's exact p-value."""

    n: int
    both: int
    only_a: int
    only_b: int
    neither: int
    difference: Interval
    p_value: float

    @property
    def rate_a(self) -> float:
        return (self.both + self.only_a) / self.n if self.n else math.nan

    @property
    def rate_b(self) -> float:
        return (self.both + self.only_b) / self.n if self.n else math.nan


def paired_success(a: Sequence[bool], b: Sequence[bool], level: float = 0.95) -> PairedSuccess:
    """Compare paired successes: ``a[i]`` and ``b[i]`` are one pair's outcomes."""
    if len(a) != len(b):
        raise ValueError(f"a and b: expected one outcome per pair each, got {len(a)} and {len(b)}")
    xa = np.asarray([bool(v) for v in a], dtype=bool)
    xb = np.asarray([bool(v) for v in b], dtype=bool)
    both, neither = int(np.sum(xa & xb)), int(np.sum(~xa & ~xb))
    only_a, only_b = int(np.sum(xa & ~xb)), int(np.sum(~xa & xb))
    return PairedSuccess(
        n=len(xa),
        both=both,
        only_a=only_a,
        only_b=only_b,
        neither=neither,
        difference=newcombe_paired(both, only_a, only_b, neither, level),
        p_value=mcnemar_exact(only_a, only_b) if len(xa) else math.nan,
    )


@dataclass(frozen=True)
class PairedMetric:
    """A continuous metric of A and B over the n pairs where both are defined: the means,
    the mean difference B − A with its paired-bootstrap interval and the sign-flip p."""

    n: int
    mean_a: float
    mean_b: float
    difference: Interval
    p_value: float


def paired_metric(
    a, b, seed: int, level: float = 0.95, resamples: int = _RESAMPLES
) -> PairedMetric:
    """Compare a continuous metric on pairs: ``a[i]``, ``b[i]`` one pair's values (None or
    NaN where undefined; such pairs are left out). ``seed``: e.g. :func:`pair_seed`."""
    xa, xb = _defined_pairs(a, b)
    return PairedMetric(
        n=int(xa.size),
        mean_a=float(xa.mean()) if xa.size else math.nan,
        mean_b=float(xb.mean()) if xb.size else math.nan,
        difference=paired_bootstrap(xa, xb, seed, level, resamples),
        p_value=sign_flip_p(xb - xa),
    )
