"""Paired statistics of the ablation (sim.evaluation.paired): hand cases, scipy, references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binomtest

from sim.evaluation.intervals import bootstrap_mean, wilson
from sim.evaluation.paired import (
    holm,
    mcnemar_exact,
    newcombe_paired,
    pair_seed,
    paired_bootstrap,
    paired_metric,
    paired_success,
    sign_flip_p,
)


@pytest.mark.parametrize(
    "b, c, p",
    [
        (0, 0, 1.0),  # no discordant pair: no evidence
        (0, 5, 2 / 32),  # 2 · P(X = 0), X ~ Bin(5, 1/2)
        (5, 0, 2 / 32),
        (0, 6, 2 / 64),
        (1, 9, 2 * (1 + 10) / 1024),  # 2 · (C(10,0) + C(10,1)) / 2^10
        (3, 3, 1.0),  # doubling past 1 is clipped
        (2, 3, 1.0),
        (6, 16, 0.052478790283203125),  # statsmodels mcnemar(exact=True), Cavo et al. 2012
    ],
)
def test_mcnemar_exact_hand_cases(b, c, p):
    assert mcnemar_exact(b, c) == pytest.approx(p, rel=1e-12)


def test_mcnemar_exact_is_scipys_two_sided_binomial_test_of_the_discordant_pairs():
    for b in range(26):
        for c in range(26):
            if b + c == 0:
                continue
            expected = binomtest(b, b + c, 0.5, alternative="two-sided").pvalue
            assert mcnemar_exact(b, c) == pytest.approx(expected, rel=1e-10, abs=1e-15), (b, c)
            assert mcnemar_exact(b, c) == mcnemar_exact(c, b)


@pytest.mark.parametrize("bad", [-1, 1.5, True, None])
def test_mcnemar_exact_names_a_bad_count(bad):
    with pytest.raises(ValueError, match="only_a: expected an int >= 0"):
        mcnemar_exact(bad, 3)


def test_newcombe_paired_matches_a_published_implementation():
    # Cavo et al. (2012) table [[59, 6], [16, 80]]: the R package contingencytables gives
    # p1 − p2 = −0.0621 (95 % CI −0.1186 to −0.0046); here A = rows, B = columns, so
    # Δ = p_B − p_A is its negative.
    delta, low, high = newcombe_paired(both=59, only_a=6, only_b=16, neither=80)
    assert delta == pytest.approx(10 / 161)
    assert low == pytest.approx(0.0046, abs=5e-5)
    assert high == pytest.approx(0.1186, abs=5e-5)


def test_newcombe_paired_without_correlation_is_the_square_and_add_of_two_wilsons():
    # ad − bc = 4·4 − 6·6 < 0 keeps φ; ad − bc = 5·5 − 5·5 = 0 makes φ = 0:
    # Δ ± sqrt(w_B² + w_A²) from the two Wilson intervals' half-widths on each side.
    a, b, c, d = 5, 5, 5, 5
    n = a + b + c + d
    pa, la, ua = wilson(a + b, n)
    pb, lb, ub = wilson(a + c, n)
    delta, low, high = newcombe_paired(a, b, c, d)
    assert delta == 0.0
    assert low == pytest.approx(-math.hypot(pb - lb, ua - pa), rel=1e-12)
    assert high == pytest.approx(math.hypot(ub - pb, pa - la), rel=1e-12)


def test_newcombe_paired_is_not_empty_without_discordant_pairs_and_stays_in_bounds():
    delta, low, high = newcombe_paired(20, 0, 0, 0)  # every pair succeeded in both
    assert delta == 0.0 and low < 0.0 < high  # Wald would give [0, 0]
    delta, low, high = newcombe_paired(0, 0, 30, 0)  # only B ever succeeds
    assert delta == 1.0 and 0.0 < low < 1.0 and high == 1.0
    assert all(math.isnan(v) for v in newcombe_paired(0, 0, 0, 0))


def test_newcombe_paired_swapping_a_and_b_mirrors_the_interval():
    d1, l1, h1 = newcombe_paired(12, 3, 9, 6)
    d2, l2, h2 = newcombe_paired(12, 9, 3, 6)
    assert (d1, l1, h1) == pytest.approx((-d2, -h2, -l2), rel=1e-12)


def test_newcombe_paired_covers_the_true_difference_about_95_percent_of_the_time():
    rng = np.random.default_rng(7)
    cells = np.array([0.45, 0.10, 0.25, 0.20])  # both, only A, only B, neither
    truth = cells[2] - cells[1]
    tables = rng.multinomial(40, cells, size=1500)
    covered = [
        low <= truth <= high for _, low, high in (newcombe_paired(*map(int, t)) for t in tables)
    ]
    assert 0.92 <= np.mean(covered) <= 0.99  # Newcombe reports ≈ 0.95 for such n


def test_paired_success_counts_the_four_kinds_of_pair():
    a = [True, True, False, False, True, False]
    b = [True, False, True, True, True, False]
    result = paired_success(a, b)
    assert (result.n, result.both, result.only_a, result.only_b, result.neither) == (6, 2, 1, 2, 1)
    assert result.rate_a == pytest.approx(3 / 6) and result.rate_b == pytest.approx(4 / 6)
    assert result.difference.estimate == pytest.approx(1 / 6)
    assert result.p_value == pytest.approx(binomtest(1, 3, 0.5).pvalue)
    with pytest.raises(ValueError, match="one outcome per pair"):
        paired_success([True], [True, False])


def test_sign_flip_p_enumerates_the_sign_vectors_exactly():
    # ±1 ±2 ±3: sums 6, 4, 2, 0, 0, −2, −4, −6; |sum| >= 6 for 2 of 8
    assert sign_flip_p([1.0, 2.0, 3.0]) == pytest.approx(0.25)
    assert sign_flip_p([1.0, -2.0, 3.0]) == pytest.approx(6 / 8)  # |2| or more
    assert sign_flip_p([0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]) == pytest.approx(2 / 32)
    assert sign_flip_p([0.0, 0.0]) == 1.0
    assert math.isnan(sign_flip_p([]))


def test_sign_flip_on_plus_minus_one_differences_is_mcnemars_test():
    for b in (0, 1, 4, 9, 17):
        for c in (0, 2, 5, 12, 25):
            d = [0.0] * 3 + [-1.0] * b + [1.0] * c  # A only: −1, B only: +1, concordant: 0
            expected = mcnemar_exact(b, c)
            for exact_up_to in (16, 0):  # enumeration where small, else the convolution
                if b + c > 20 and exact_up_to:
                    continue
                p = sign_flip_p(d, exact_up_to=exact_up_to)
                assert p == pytest.approx(expected, rel=1e-9, abs=1e-15), (b, c, exact_up_to)


def test_sign_flip_convolution_agrees_with_the_enumeration_and_reaches_tiny_p():
    rng = np.random.default_rng(3)
    for _ in range(5):
        d = rng.normal(0.3, 1.0, size=18)
        exact = sign_flip_p(d, exact_up_to=18)
        assert sign_flip_p(d, exact_up_to=10) == pytest.approx(exact, abs=2e-3)
    # forty pairs all in one direction: p = 2 / 2^40, far below any Monte Carlo 1/(R + 1)
    assert sign_flip_p(np.linspace(0.1, 0.5, 40)) == pytest.approx(2.0**-39, rel=1e-9)


def test_holm_hand_case_and_reference_values():
    # sorted 0.005·4, 0.01·3, 0.03·2, 0.04·1 = 0.02, 0.03, 0.06, 0.04 -> running max
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    # statsmodels multipletests(method="holm")
    p = [0.01, 0.04, 0.03, 0.005, 0.2, 0.0001, 0.6]
    assert holm(p) == pytest.approx([0.05, 0.12, 0.12, 0.03, 0.4, 0.0007, 0.6])
    assert holm([0.3, 0.4]) == pytest.approx([0.6, 0.6])  # 0.4 · 1 < 0.6: the running max
    assert holm([0.9, 0.8]) == pytest.approx([1.0, 1.0])  # 0.8 · 2 clipped at 1
    assert holm([]).shape == (0,)


def test_holm_leaves_undefined_tests_out_of_the_family():
    adjusted = holm([0.01, math.nan, 0.04])
    assert adjusted[0] == pytest.approx(0.02) and adjusted[2] == pytest.approx(0.04)
    assert math.isnan(adjusted[1])
    with pytest.raises(ValueError, match="p_values"):
        holm([0.5, 1.5])


def test_holm_is_between_the_raw_p_and_bonferroni():
    p = np.random.default_rng(0).uniform(0, 0.2, size=25)
    adjusted = holm(p)
    assert np.all(adjusted >= p) and np.all(adjusted <= np.minimum(1, 25 * p) + 1e-15)
    order = np.argsort(p)
    assert np.all(np.diff(adjusted[order]) >= 0)


def test_pair_seed_depends_on_the_set_only_and_is_stable():
    keys = [("1", "flat", "none", 5), ("2", "flat", "none", 7), ("1", "ramp@0.1", "none", 5)]
    assert pair_seed(keys) == pair_seed(reversed(keys))
    assert pair_seed(keys) != pair_seed(keys[:2])
    assert 0 <= pair_seed(keys) < 2**63
    # a fixed number: the seed may not depend on the process (no hash randomisation)
    assert pair_seed([("1", "flat", "none", 5)]) == 3170140267270673177


def test_paired_bootstrap_uses_the_pairing():
    rng = np.random.default_rng(11)
    a = rng.uniform(0.0, 1.0, size=30)  # seeds differ a lot between each other ...
    b = a + 0.02 + rng.normal(0.0, 0.005, size=30)  # ... B is A plus a small effect
    mean, low, high = paired_bootstrap(a, b, seed=4)
    assert mean == pytest.approx(np.mean(b - a))
    assert 0.0 < low < mean < high < 0.04  # the paired interval sees the effect
    _, a_low, a_high = bootstrap_mean(a, seed=4)
    _, b_low, b_high = bootstrap_mean(b, seed=4)
    assert b_low < a_high  # the separate intervals overlap: unpaired, no verdict
    assert paired_bootstrap(a, b, seed=4) == paired_bootstrap(a, b, seed=4)
    assert paired_bootstrap(a, b, seed=4) != paired_bootstrap(a, b, seed=5)


def test_paired_bootstrap_width_is_the_normal_theory_width_for_a_large_sample():
    rng = np.random.default_rng(2)
    d = rng.normal(0.3, 1.0, size=400)
    mean, low, high = paired_bootstrap(np.zeros(400), d, seed=1)
    expected = 2 * 1.959964 * d.std(ddof=1) / math.sqrt(400)
    assert high - low == pytest.approx(expected, rel=0.08)
    assert low < mean < high


def test_paired_bootstrap_leaves_out_pairs_with_an_undefined_value():
    a = [1.0, None, 2.0, 3.0, float("nan")]
    b = [1.5, 9.0, None, 3.5, 4.0]
    result = paired_metric(a, b, seed=0)
    assert result.n == 2 and result.mean_a == pytest.approx(2.0) and result.mean_b == 2.5
    assert tuple(result.difference) == (0.5, 0.5, 0.5)  # both defined pairs differ by 0.5
    assert result.p_value == pytest.approx(0.5)  # ±0.5 ±0.5: |sum| >= 1 for 2 of 4
    assert all(math.isnan(v) for v in paired_bootstrap([None], [1.0], seed=0))
    assert math.isnan(paired_metric([None], [1.0], seed=0).p_value)


def test_paired_bootstrap_names_bad_arguments():
    with pytest.raises(ValueError, match="seed"):
        paired_bootstrap([1.0], [2.0], seed=-1)
    with pytest.raises(ValueError, match="resamples"):
        paired_bootstrap([1.0], [2.0], seed=0, resamples=10)
    with pytest.raises(ValueError, match="one value per pair"):
        paired_bootstrap([1.0, 2.0], [2.0], seed=0)
    with pytest.raises(ValueError, match="level"):
        paired_bootstrap([1.0], [2.0], seed=0, level=95)
