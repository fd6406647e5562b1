from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest

from sim.evaluation.intervals import bootstrap_mean, wilson

Z = 1.959963984540054  # Φ⁻¹(0.975)


def test_wilson_at_zero_and_all_successes_has_the_closed_form_bound():
    for n in (1, 5, 10, 20, 100):
        p, low, high = wilson(0, n)
        assert (p, low) == (0.0, 0.0)
        assert high == pytest.approx(Z**2 / (n + Z**2), rel=1e-12)
        p, low, high = wilson(n, n)
        assert (p, high) == (1.0, 1.0)
        assert low == pytest.approx(n / (n + Z**2), rel=1e-12)


def _wilson_decimal(k: int, n: int) -> tuple[Decimal, Decimal]:
    """The Wilson bounds (k + z²/2 ∓ z·sqrt(k(n − k)/n + z²/4)) / (n + z²) in 40-digit
    decimal arithmetic: an independent evaluation (another arrangement of the formula,
    no floating point) of what ``wilson`` computes."""
    with localcontext() as ctx:
        ctx.prec = 40
        z, k_, n_ = Decimal(repr(Z)), Decimal(k), Decimal(n)
        root = (k_ * (n_ - k_) / n_ + z * z / 4).sqrt()
        return (k_ + z * z / 2 - z * root) / (n_ + z * z), (k_ + z * z / 2 + z * root) / (
            n_ + z * z
        )


@pytest.mark.parametrize(
    "k, n, low, high",
    [
        (5, 10, "0.2365930905125640", "0.7634069094874360"),
        (0, 10, "0", "0.2775327998628892"),
        (9, 10, "0.5958499732047615", "0.9821237869049271"),
        (17, 20, "0.6395811352592431", "0.9476312541037834"),  # 0.9476306 was 6.5e-7 off
        (1, 3, "0.06149194472039624", "0.7923403991979522"),
    ],
)
def test_wilson_matches_known_counts(k, n, low, high):
    # the table is _wilson_decimal's output rounded to 16 digits, checked against it
    exact_low, exact_high = _wilson_decimal(k, n)
    assert abs(exact_low - Decimal(low)) < Decimal("1e-16")
    assert abs(exact_high - Decimal(high)) < Decimal("1e-16")
    interval = wilson(k, n)
    assert interval.estimate == pytest.approx(k / n)
    assert interval.low == pytest.approx(float(exact_low), rel=1e-12, abs=1e-15)
    assert interval.high == pytest.approx(float(exact_high), rel=1e-12)


def test_wilson_symmetric_case_is_the_closed_form():
    for n in (2, 10, 40):
        half = Z * math.sqrt(n / 4 + Z**2 / 4) / (n + Z**2)
        _, low, high = wilson(n // 2, n)
        assert (low, high) == (pytest.approx(0.5 - half), pytest.approx(0.5 + half))


def test_wilson_rejects_bad_counts():
    with pytest.raises(ValueError, match="successes"):
        wilson(11, 10)
    with pytest.raises(ValueError, match="trials"):
        wilson(0, -1)
    with pytest.raises(ValueError, match="level"):
        wilson(1, 2, level=1.5)
    assert all(math.isnan(v) for v in wilson(0, 0))


def test_bootstrap_of_two_values_is_the_binomial_quantiles():
    # resampled means of five 0s and five 1s are Binomial(10, 1/2) / 10, whose 2.5 % and
    # 97.5 % quantiles are 2/10 and 8/10 (cdf(1) = 0.011, cdf(2) = 0.055, cdf(7) = 0.945)
    interval = bootstrap_mean([0.0] * 5 + [1.0] * 5, seed=0, resamples=20_000)
    assert interval == (0.5, 0.2, 0.8)


def test_bootstrap_of_a_large_normal_sample_is_the_normal_interval():
    data = np.random.default_rng(1).normal(3.0, 2.0, size=400)
    mean, low, high = bootstrap_mean(data, seed=2)
    half = Z * data.std(ddof=1) / math.sqrt(len(data))
    assert mean == pytest.approx(data.mean())
    assert low == pytest.approx(mean - half, abs=0.03 * half + 1e-3)
    assert high == pytest.approx(mean + half, abs=0.03 * half + 1e-3)


def test_bootstrap_is_seeded_skips_undefined_values_and_is_degenerate_for_a_constant():
    values = [0.1, None, 0.3, float("nan"), 0.2, 0.5]
    assert bootstrap_mean(values, seed=4) == bootstrap_mean(values, seed=4)
    spread = np.random.default_rng(0).normal(size=30)
    assert bootstrap_mean(spread, seed=4) != bootstrap_mean(spread, seed=5)
    assert bootstrap_mean(values, seed=4).estimate == pytest.approx(0.275)
    assert bootstrap_mean([0.7] * 6, seed=0) == pytest.approx((0.7, 0.7, 0.7), abs=1e-15)
    assert all(math.isnan(v) for v in bootstrap_mean([None, None], seed=0))
    with pytest.raises(ValueError, match="seed"):
        bootstrap_mean([1.0], seed=-1)


def test_the_bootstrap_seed_is_a_function_of_the_record_set():
    from sim.evaluation.intervals import bootstrap_records, record_set_seed

    recs = [
        {"controller": "proposed", "path": "1", "terrain": "flat", "seed": s, "x": 0.1 * s}
        for s in range(12)
    ]
    assert record_set_seed(recs) == record_set_seed(recs[::-1])  # order does not matter
    assert record_set_seed(recs) != record_set_seed(recs[1:])
    assert record_set_seed(recs) != record_set_seed([{**r, "variant": "no_sp"} for r in recs])
    assert bootstrap_records(recs[::-1], "x") == bootstrap_records(recs, "x")
    # records where the metric is undefined are not part of the set the mean is over
    undefined = {"controller": "proposed", "path": "1", "terrain": "flat", "seed": 99, "x": None}
    assert bootstrap_records([*recs, undefined], "x") == bootstrap_records(recs, "x")
