"""A spec file (JSON and TOML) round-trips on random small graphs (issue 22)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from pgm_strategies import small_graphs

from pgm import graph_to_spec, load_graph, save_graph


@given(small_graphs(), st.sampled_from(["json", "toml"]))
def test_a_spec_file_round_trips(graph, suffix):
    with tempfile.TemporaryDirectory() as folder:  # not tmp_path: one per example
        path = Path(folder) / f"g.{suffix}"
        save_graph(graph, path)
        back = load_graph(path)
    assert graph_to_spec(back) == graph_to_spec(graph)
    for mine, theirs in zip(graph.factors, back.factors):
        np.testing.assert_array_equal(theirs.log_potential, mine.log_potential)
