"""uai_task.solve(method="auto"): the rule decides before contracting (pgm.infer.auto_rule),
exact below the estimated-cost limit, IJGP (MAR), importance sampling with the tightened
mini-bucket (PR) or the MAP search above it, and the answer says which ran and whether it
is exact."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from pgm import FactorGraph, SpecError, TabularFactor, Variable
from pgm.formats.uai import read_uai
from pgm.infer.auto_rule import EXACT_SECONDS, MAX_PLUS_PRICE, PASSES, decide
from pgm.infer.contraction_plan import estimated_seconds
from pgm.infer.ijgp import IJGPConvergenceWarning
from pgm.infer.uai_task import solve
from pgm.tables import evaluate


def _grid(n: int, seed: int, coupling: float) -> FactorGraph:
    rng = np.random.default_rng(seed)
    vs = [Variable(f"x{i}", [0, 1, 2]) for i in range(n * n)]
    fs = [TabularFactor(f"u{i}", [f"x{i}"], rng.normal(0, 0.3, 3)) for i in range(n * n)]
    for i in range(n * n):
        for j in (i + 1, i + n):
            if j < n * n and (j == i + n or j % n):
                table = rng.normal(0, coupling, (3, 3))
                fs.append(TabularFactor(f"p{i}_{j}", [f"x{i}", f"x{j}"], table))
    return FactorGraph(vs, fs)


GRID = _grid(5, 2, 0.8)
EVIDENCE = {0: 2, 12: 1}
TOO_SLOW = 1e-12  # estimated seconds: every contraction is past it


def test_a_small_problem_is_answered_exactly():
    exact = solve(GRID, EVIDENCE, "MAR")
    got = solve(GRID, EVIDENCE, "MAR", method="auto")
    assert got.method == "contract" and got.exact and got.stats["auto"]["exact"]
    assert "≤ 6 s" in got.stats["auto"]["reason"]
    assert got.log_z == pytest.approx(exact.log_z, abs=1e-12)
    for p, q in zip(got.marginals, exact.marginals):
        np.testing.assert_allclose(p, q, atol=1e-12)


def test_the_rule_prices_the_tree_before_contracting():
    tables = evaluate(GRID, None).observe(EVIDENCE)
    decision = decide(GRID, tables, "MAR", 8_000_000_000)
    assert decision.exact
    assert decision.estimated_s == pytest.approx(PASSES["MAR"] * estimated_seconds(decision.plan))
    # the same tree and figures on every call (a price from the structure, not a clock)
    again = decide(GRID, tables, "MAR", 8_000_000_000)
    assert again.plan.steps == decision.plan.steps and again.estimated_s == decision.estimated_s
    assert decision.estimated_s < EXACT_SECONDS
    slow = decide(GRID, tables, "MAR", 8_000_000_000, exact_seconds=TOO_SLOW)
    assert not slow.exact and "> 1e-12 s" in slow.reason
    small = decide(GRID, tables, "PR", 100)
    assert not small.exact and "> the budget" in small.reason
    assert decide(GRID, tables, "PR", 8_000_000_000).estimated_s == pytest.approx(
        decision.estimated_s / 3
    )
    # max-plus steps are priced MAX_PLUS_PRICE times a sum-product step's
    assert decide(GRID, tables, "MAP", 8_000_000_000).estimated_s == pytest.approx(
        decision.estimated_s * MAX_PLUS_PRICE
    )


def test_past_the_limit_ijgp_answers_and_says_so():
    exact = solve(GRID, EVIDENCE, "MAR")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # converged: no warning
        got = solve(GRID, EVIDENCE, "MAR", method="auto", exact_seconds=TOO_SLOW)
    assert got.method == "ijgp" and not got.stats["auto"]["exact"]
    report = got.stats["ijgp"]
    assert report["converged"] and report["iterations"] >= 1
    # a 5 × 5 grid fits one cluster budget: a join tree, so IJGP is exact and says so
    assert got.exact == (report["splits"] == 0)
    assert got.marginals[0].tolist() == [0.0, 0.0, 1.0]  # observed: a point mass
    h = [
        math.sqrt(0.5 * float(np.sum((np.sqrt(p) - np.sqrt(q)) ** 2)))
        for p, q in zip(got.marginals, exact.marginals)
    ]
    assert max(h) < 1e-6 if got.exact else max(h) < 0.05


def test_pr_past_the_limit_samples_with_the_tightened_bound():
    exact = solve(GRID, EVIDENCE, "PR")
    # mini-buckets of at most 9 states (the budget's 72 bytes): buckets are split
    split = {
        "method": "auto",
        "exact_seconds": TOO_SLOW,
        "memory_budget": 72,
        "approx_seconds": 1.0,
    }
    got = solve(GRID, EVIDENCE, "PR", **split)
    assert got.method == "wmb-is" and not got.exact and got.stats["estimate"] == "wmb-is"
    assert got.stats["wmb"]["splits"] > 0 and got.stats["samples"] > 0
    assert got.stats["wmb"]["upper"] < got.stats["wmb"]["initial"]  # tightened
    assert got.stats["lower_bound"] <= exact.log_z <= got.stats["upper_bound"] + 1e-9
    assert got.stats["upper_bound_log10"] == pytest.approx(got.stats["upper_bound"] / math.log(10))
    assert got.stats["confidence"] == 0.95
    assert abs(got.log10_z - exact.log10_z) < 0.05
    other = solve(GRID, EVIDENCE, "PR", **split, seed=1)
    assert other.log_z != got.log_z and abs(other.log10_z - exact.log10_z) < 0.05
    # mini-buckets of 2^18 states hold the whole grid's buckets: exact, no sampling error
    whole = solve(GRID, EVIDENCE, "PR", method="auto", exact_seconds=TOO_SLOW)
    assert whole.method == "wmb-is" and whole.exact and whole.stats["samples"] == 0
    assert whole.log_z == pytest.approx(exact.log_z, abs=1e-9)


def test_ijgp_not_converging_warns_through_auto():
    strong = _grid(12, 1, 3.0)  # width 12: 3^13-state clusters, more than one fits no budget
    with pytest.warns(IJGPConvergenceWarning):
        got = solve(strong, {}, "MAR", method="auto", exact_seconds=TOO_SLOW, approx_seconds=1e-6)
    assert got.method == "ijgp" and not got.exact
    assert got.stats["ijgp"]["stopped"] == "time_limit" and not got.stats["ijgp"]["converged"]
    assert got.stats["ijgp"]["splits"] > 0 and got.stats["ijgp"]["iterations"] == 1


def test_map_past_the_limit_is_the_search_with_a_bound():
    exact = solve(GRID, EVIDENCE, "MAP")
    got = solve(GRID, EVIDENCE, "MAP", method="auto", exact_seconds=TOO_SLOW)
    assert got.method == "search" and not got.stats["auto"]["exact"] and "search" in got.stats
    assert got.log_value <= exact.log_value + 1e-9 <= got.stats["upper_bound"] + 2e-9
    # a grid this small: the search finds the optimum, at the evidence's values
    assert got.log_value == pytest.approx(exact.log_value, abs=1e-9)
    assert got.assignment[0] == 2 and got.assignment[12] == 1
    alone = solve(GRID, EVIDENCE, "MAP", method="search")
    assert alone.method == "search" and "auto" not in alone.stats
    assert alone.log_value == pytest.approx(exact.log_value, abs=1e-9)
    with pytest.raises(SpecError, match="'search' answers task MAP only"):
        solve(GRID, EVIDENCE, "MAR", method="search")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"approx_seconds": 0}, "approx_seconds must be a positive number"),
        ({"exact_seconds": -1.0}, "exact_seconds must be a positive number"),
        ({"method": "ijgp"}, "unknown UAI solver method 'ijgp'"),
        ({"seed": 1.5}, "seed must be an integer"),
    ],
)
def test_bad_options_are_rejected(options, message):
    with pytest.raises(SpecError, match=message):
        solve(GRID, EVIDENCE, "MAR", **{"method": "auto", **options})


def test_the_rules_tree_search_stops_at_its_clock():
    # linkage_16 (development subset) runs searches after min-fill: a clock of 1e-9 s
    # drops them (the min-fill trees always run) and says so; the full search does not
    graph = read_uai(Path(__file__).parents[2] / "data" / "uai2014" / "MAR" / "linkage_16.uai.gz")
    tables = evaluate(graph, None)
    searched = decide(graph, tables, "PR", 8_000_000_000).report()["searches"]
    stopped = decide(graph, tables, "PR", 8_000_000_000, search_clock=1e-9).report()["searches"]
    assert "clock-stop" not in searched and len(searched) > 2
    assert stopped[-1] == "clock-stop" and "min-fill" in stopped
    assert len(stopped) <= len(searched)
