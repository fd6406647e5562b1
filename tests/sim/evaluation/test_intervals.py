from __future__ import annotations

import math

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


@pytest.mark.parametrize(
    "k, n, low, high",
    [
        (5, 10, 0.2365931, 0.7634069),  # symmetric: 0.5 ± z sqrt(n/4 + z²/4) / (n + z²)
        (0, 10, 0.0, 0.2775328),
        (9, 10, 0.5958500, 0.9821238),
        (17, 20, 0.6395811, 0.9476306),  # by hand: 0.793606 ± 0.154025
        (1, 3, 0.0614919, 0.7923403),
    ],
)
def test_wilson_matches_known_counts(k, n, low, high):
    interval = wilson(k, n)
    assert interval.estimate == pytest.approx(k / n)
    assert interval.low == pytest.approx(low, abs=1e-6)
    assert interval.high == pytest.approx(high, abs=1e-6)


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
