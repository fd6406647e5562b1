from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from pgm import (
    FactorGraph,
    NeuralFactor,
    SpecError,
    TabularFactor,
    Variable,
    graph_from_spec,
    graph_to_spec,
    infer,
    load_graph,
    load_weights,
    save_graph,
    score,
)
from pgm.spec import save_weights

TABLE_SPEC = {
    "variables": {"a": [0, 1, 2], "b": [10, 20]},
    "contexts": [],
    "factors": [
        {
            "name": "fa",
            "scope": ["a"],
            "context": [],
            "kind": "table",
            "log_potential": [0.0, 2.0, 1.0],
        },
        {
            "name": "fab",
            "scope": ["a", "b"],
            "context": [],
            "kind": "table",
            "log_potential": [[0.0, 0.5], [0.0, -3.0], [1.5, 0.0]],
        },
    ],
}


def _mixed_graph(seed=0):
    rng = np.random.default_rng(seed)
    return FactorGraph(
        [
            Variable("x", [0.5, 1.5, 2.5]),
            Variable("y", ["up", "down"]),
            Variable("z", [1, 2, 3, 4]),
        ],
        [
            NeuralFactor("nx", ["x"], context=["E"], hidden=[4], seed=3),
            NeuralFactor("nyx", ["y", "x"], context=["E", "B"], hidden=[], seed=4),
            TabularFactor("tzy", ["z", "y"], rng.normal(size=(4, 2))),
        ],
        contexts=["E", "B"],
    )


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_round_trip_gives_identical_scores(tmp_path, suffix):
    graph = _mixed_graph()
    with torch.no_grad():  # weights unlike the seeded ones, so loading must really load them
        graph.factor("nx").network.mlp[0].weight.mul_(3.0)
    weights = save_graph(graph, tmp_path / f"g{suffix}")
    assert weights == tmp_path / "g.safetensors"
    loaded = load_graph(tmp_path / f"g{suffix}")
    ctx = {"E": 0.04, "B": -0.3}
    for row in np.ndindex(*graph.sizes):
        a = graph.assignment_of(row)
        assert score(loaded, a, ctx) == score(graph, a, ctx)
    assert graph_to_spec(loaded) == graph_to_spec(graph)
    np.testing.assert_array_equal(infer(loaded, ctx, 5).indices, infer(graph, ctx, 5).indices)


def test_a_table_only_spec_needs_no_weights(tmp_path):
    path = tmp_path / "t.json"
    path.write_text(json.dumps(TABLE_SPEC))
    graph = load_graph(path)
    assert infer(graph, None, 1).best == {"a": 2, "b": 10}
    assert save_graph(graph, tmp_path / "again.toml") is None


def test_json_and_toml_share_one_schema(tmp_path):
    graph = graph_from_spec(TABLE_SPEC)
    save_graph(graph, tmp_path / "g.toml")
    save_graph(graph, tmp_path / "g.json")
    assert graph_to_spec(load_graph(tmp_path / "g.toml")) == graph_to_spec(
        load_graph(tmp_path / "g.json")
    )


def _spec_with(**changes):
    spec = json.loads(json.dumps(TABLE_SPEC))
    for path, value in changes.items():
        target = spec
        keys = path.split("__")
        for k in keys[:-1]:
            target = target[int(k)] if isinstance(target, list) else target[k]
        last = keys[-1]
        if isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return spec


BAD_SPECS = {
    "unknown-variable": (_spec_with(factors__1__scope=["a", "c"]), "unknown variable 'c' in scope"),
    "wrong-table-shape": (
        _spec_with(factors__1__log_potential=[[0.0, 0.5, 1.0], [0.0, 1.0, 2.0]]),
        r"factor 'fab': log_potential has shape \[2, 3\]",
    ),
    "duplicate-factor": (
        _spec_with(factors__1__name="fa"),
        "duplicate factor name 'fa'",
    ),
    "undeclared-context": (
        _spec_with(factors__0={"name": "n", "scope": ["a"], "context": ["E"], "kind": "neural"}),
        "context 'E' is not declared",
    ),
    "nan-in-table": (_spec_with(factors__0__log_potential=[0.0, float("nan"), 1.0]), "NaN or inf"),
    "inf-in-table": (_spec_with(factors__0__log_potential=[0.0, float("inf"), 1.0]), "NaN or inf"),
    "empty-domain": (_spec_with(variables__b=[]), "variable 'b': empty domain"),
    "bad-kind": (_spec_with(factors__0__kind="mlp"), "kind must be 'neural' or 'table'"),
    "unknown-key": (_spec_with(factors__0__potential=[1]), "unknown key 'potential'"),
    "missing-factors": ({"variables": {"a": [1]}}, "missing key 'factors'"),
}


@pytest.mark.parametrize("name", list(BAD_SPECS))
def test_bad_specs_raise_clear_errors(name):
    spec, match = BAD_SPECS[name]
    with pytest.raises(SpecError, match=match):
        graph_from_spec(spec)


def test_duplicate_variable_names_in_toml_are_caught(tmp_path):
    path = tmp_path / "dup.toml"
    path.write_text('[variables]\na = [1, 2]\na = [3]\n\n[[factors]]\nname = "f"\n')
    with pytest.raises(SpecError, match="not valid TOML"):
        load_graph(path)


def test_duplicate_variable_names_in_json_are_caught(tmp_path):
    path = tmp_path / "dup.json"
    path.write_text('{"variables": {"a": [1, 2], "a": [3]}, "factors": []}')
    with pytest.raises(SpecError, match="duplicate key 'a'"):
        load_graph(path)


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_truncated_spec_file(tmp_path, suffix):
    full = tmp_path / f"full{suffix}"
    save_graph(graph_from_spec(TABLE_SPEC), full)
    cut = tmp_path / f"cut{suffix}"
    text = full.read_text()
    cut.write_text(text[: len(text) * 2 // 3])
    with pytest.raises(SpecError, match="not valid|missing key|log_potential"):
        load_graph(cut)


def test_missing_spec_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="spec file not found"):
        load_graph(tmp_path / "nope.json")


@pytest.fixture
def saved(tmp_path):
    graph = _mixed_graph()
    save_graph(graph, tmp_path / "g.json")
    return tmp_path / "g.json", tmp_path / "g.safetensors"


def test_missing_weights_file_is_an_error(saved):
    spec, weights = saved
    weights.unlink()
    with pytest.raises(FileNotFoundError, match="weights file not found"):
        load_graph(spec)


@pytest.mark.parametrize("keep", [0.5, 0.9, 0.02], ids=["half", "most", "header-only"])
def test_truncated_weights_are_an_error(saved, keep):
    spec, weights = saved
    data = weights.read_bytes()
    weights.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(SpecError, match="not a readable safetensors file"):
        load_graph(spec)


def test_corrupted_weights_header_is_an_error(saved):
    spec, weights = saved
    data = bytearray(weights.read_bytes())
    data[8:20] = b"#" * 12  # inside the JSON header
    weights.write_bytes(bytes(data))
    with pytest.raises(SpecError, match="not a readable safetensors file"):
        load_graph(spec)


def test_a_pickle_is_never_loaded(saved, tmp_path):
    spec, weights = saved
    torch.save({"nx/mlp.0.weight": torch.zeros(3)}, weights)  # a pickle, not safetensors
    with pytest.raises(SpecError, match="not a readable safetensors file"):
        load_graph(spec)


def test_mismatched_weights_are_an_error(tmp_path):
    small = _mixed_graph()
    other = FactorGraph(
        small.variables,
        [
            NeuralFactor("nx", ["x"], context=["E"], hidden=[6], seed=3),
            NeuralFactor("nyx", ["y", "x"], context=["E", "B"], hidden=[], seed=4),
            small.factor("tzy"),
        ],
        contexts=["E", "B"],
    )
    save_weights(other, tmp_path / "w.safetensors")
    with pytest.raises(SpecError, match=r"factor 'nx'.*has shape \[6, 1\].*needs \[4, 1\]"):
        load_weights(small, tmp_path / "w.safetensors")


def test_weights_for_an_unknown_factor_are_an_error(tmp_path):
    from safetensors.torch import save_file

    graph = _mixed_graph()
    save_weights(graph, tmp_path / "w.safetensors")
    from safetensors.torch import load_file

    tensors = load_file(tmp_path / "w.safetensors")
    tensors["ghost/mlp.0.weight"] = torch.zeros(2, 2)
    save_file(tensors, tmp_path / "w2.safetensors")
    with pytest.raises(SpecError, match="unknown neural factor 'ghost'"):
        load_weights(graph, tmp_path / "w2.safetensors")


def test_nan_weights_are_an_error(tmp_path):
    graph = _mixed_graph()
    with torch.no_grad():
        graph.factor("nx").network.mlp[0].bias[0] = math.nan
    save_weights(graph, tmp_path / "w.safetensors")
    with pytest.raises(SpecError, match="NaN or inf"):
        load_weights(_mixed_graph(), tmp_path / "w.safetensors")
