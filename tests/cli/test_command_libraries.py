"""The small libraries behind compare-backends, infer's timing and train rl's config,
called from Python (gaitgraph.backend_comparison, gaitgraph.rl_config)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from gaitgraph.backend_comparison import compare_with_exact, random_contexts, timed_ms
from gaitgraph.errors import UserError

ROOT = Path(__file__).resolve().parents[2]

#: a=0 looks best alone, but (a=1, b=0) is the MAP (5.0 nats against 1.0): a beam of
#: width 1 keeps a=0 and ends 4.0 nats short
TRAP = {
    "variables": {"a": [0, 1], "b": [0, 1]},
    "contexts": [],
    "factors": [
        {"name": "fa", "scope": ["a"], "context": [], "kind": "table",
         "log_potential": [1.0, 0.0]},
        {"name": "fab", "scope": ["a", "b"], "context": [], "kind": "table",
         "log_potential": [[0.0, 0.0], [5.0, 0.0]]},
    ],
}  # fmt: skip


def test_compare_with_exact_measures_the_narrow_beams_regret():
    from pgm import graph_from_spec

    graph = graph_from_spec(TRAP)
    backends = [("beam", {"width": 1}), ("enumerate", {})]
    compare_with_exact(graph, backends, [{}, {}, {}], top_k=1)  # warm: imports, plans
    started = time.perf_counter()
    rows = compare_with_exact(graph, backends, [{}, {}, {}], top_k=1)
    wall_ms = (time.perf_counter() - started) * 1e3
    beam, enumerate_ = rows
    assert beam["backend"] == "beam" and beam["options"] == {"width": 1}
    assert beam["top1_agreement"] == 0.0 and beam["top1_regret"] == pytest.approx(4.0)
    assert enumerate_["top1_agreement"] == 1.0 and enumerate_["top1_regret"] == 0.0
    assert enumerate_["fallbacks"] == 0
    # medians of per-context times in ms: positive, and within the whole call's time
    assert 0.0 < enumerate_["median_ms"] < wall_ms and 0.0 < beam["median_ms"] < wall_ms


def test_random_contexts_are_seeded_and_inside_their_ranges():
    bounds = {"E": (0.0, 0.1), "B": (-1.0, 1.0)}
    first = random_contexts(bounds, 20, seed=4)
    assert first == random_contexts(bounds, 20, seed=4) != random_contexts(bounds, 20, seed=5)
    assert all(0.0 <= c["E"] <= 0.1 and -1.0 <= c["B"] <= 1.0 for c in first)


def test_timed_ms_times_the_second_call():
    import time

    exits = []

    def call() -> int:
        time.sleep(0.02)  # each call lasts >= 20 ms
        exits.append(time.perf_counter())
        return len(exits)

    result, ms = timed_ms(call)
    end = time.perf_counter()
    assert result == 2 and len(exits) == 2
    assert ms >= 20.0  # the timed call's own sleep
    assert ms <= (end - exits[0]) * 1e3  # nothing before the first call ended is timed


def test_rl_config_applies_the_command_lines_overrides():
    from gaitgraph.rl_config import read_rl_config, rl_config

    table = read_rl_config(ROOT / "configs" / "rl.toml")
    config = rl_config(table, updates=3, seed=9, executor="serial", graph=None, workers=None)
    assert config.ppo.updates == 3 and config.ppo.seed == 9 and config.executor == "serial"
    assert config.graph == "fig5"  # None: not given, the file's value stays
    assert rl_config(table).ppo.updates == table["ppo"]["updates"]
    with pytest.raises(UserError, match="--config: no such file"):
        read_rl_config(ROOT / "no_such.toml")
