"""Importance sampling with the mini-bucket proposal against brute force: weights never
above the bound, unbiased for Z, seeded, exact with no split, a lower bound that holds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_wmb import SEEDS, _case

from pgm import SpecError
from pgm.infer.wmb import forward_messages, wmb
from pgm.infer.wmb_sampling import _draw, wmb_importance
from pgm.tables import logsumexp


@pytest.mark.parametrize("seed", SEEDS[:8])
def test_weights_are_bounded_and_their_mean_is_z(seed):
    tables, order, log_z = _case(seed, evidence=seed % 2 == 1)
    bound = wmb(tables, order, ibound=1)
    log_w = _draw(tables, bound, forward_messages(bound.nodes, bound.buckets), 40_000,
                  np.random.default_rng(seed))  # fmt: skip
    assert log_w.max() <= bound.upper + 1e-9
    w = np.exp(log_w - log_z)  # mean 1 (unbiased), within a few standard errors
    assert abs(w.mean() - 1.0) <= 5 * w.std() / math.sqrt(w.size) + 1e-12


def test_no_split_every_weight_is_z():
    tables, order, log_z = _case(5)
    bound = wmb(tables, order)  # no limit: one join tree
    got = wmb_importance(tables, bound, samples=500, seed=3)
    assert bound.exact and got.log_z == pytest.approx(log_z, abs=1e-9)
    assert got.ess == pytest.approx(500) and got.zero == 0


def test_seeded():
    tables, order, _ = _case(14)
    bound = wmb(tables, order, ibound=1)
    a, b = (wmb_importance(tables, bound, samples=300, seed=7) for _ in range(2))
    c = wmb_importance(tables, bound, samples=300, seed=8)
    assert a.log_z == b.log_z and a.lower == b.lower
    assert c.log_z != a.log_z


def test_the_estimate_is_close_and_the_lower_bound_holds():
    errors = []
    for seed in SEEDS:
        tables, order, log_z = _case(seed)
        bound = wmb(tables, order, ibound=1)
        got = wmb_importance(tables, bound, samples=4_000, seed=seed)
        assert got.lower <= log_z <= got.upper + 1e-9  # at 95 %: holds on all 15 here
        assert got.samples == 4_000 and got.confidence == 0.95
        errors.append(abs(got.log_z - log_z))
    assert max(errors) < 0.05  # measured: 0.016


def test_hard_zeros_give_zero_weights_not_nans():
    tables, order, log_z = _case(8, zeros=0.3)
    bound = wmb(tables, order, ibound=1)
    got = wmb_importance(tables, bound, samples=20_000, seed=1)
    assert np.isfinite(got.log_z) and got.lower <= log_z <= got.upper + 1e-9
    assert abs(got.log_z - log_z) < 0.1


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"samples": 0}, "samples must be a positive integer"),
        ({"batch": 1.5}, "batch must be a positive integer"),
        ({"delta": 1.0}, "delta must be in"),
        ({"grace": -1.0}, "grace must be a number of seconds"),
    ],
)
def test_bad_options_are_named(options, match):
    tables, order, _ = _case(2)
    bound = wmb(tables, order, ibound=1)
    with pytest.raises(SpecError, match=match):
        wmb_importance(tables, bound, **options)


def test_logsumexp_of_the_weights_is_the_estimate():
    tables, order, _ = _case(20)
    bound = wmb(tables, order, ibound=1)
    got = wmb_importance(tables, bound, samples=1000, batch=1000, seed=2)
    log_w = _draw(tables, bound, forward_messages(bound.nodes, bound.buckets), 1000,
                  np.random.default_rng(2))  # fmt: skip
    assert got.log_z == pytest.approx(float(logsumexp(log_w, 0)) - math.log(1000), abs=1e-12)


def test_every_weight_zero_draws_on_for_the_grace():
    tables, order, log_z = _case(14, zeros=0.5)  # half the entries hard zeros
    bound = wmb(tables, order, ibound=1)
    # seed 0's first sample has zero weight (found by trying seeds): with no time left
    # the sampling stops after that batch of one, with grace it draws on
    quick = wmb_importance(tables, bound, samples=10**6, batch=1, seed=0, time_limit=0.0)
    assert quick.samples == 1 and quick.zero == 1 and quick.log_z == -np.inf
    patient = wmb_importance(
        tables, bound, samples=10**6, batch=1, seed=0, time_limit=0.0, grace=30.0
    )
    assert 1 < patient.samples < 10**6 and patient.zero < patient.samples
    assert patient.lower <= log_z <= patient.upper + 1e-9
