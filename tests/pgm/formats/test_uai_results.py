"""UAI competition files: .evid in both forms, .MAR / .PR / .MAP read and written, errors
by line, and the real files of tests/data/uai2014 read as published."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from pgm.formats import (
    FormatError,
    evidence_by_name,
    format_evidence,
    format_result,
    parse_evidence,
    parse_result,
    read_evidence,
    read_graph,
    read_result,
    write_result,
)

DATA = Path(__file__).parents[2] / "data" / "uai2014"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("3 10 0 13 1 16 2\n", {10: 0, 13: 1, 16: 2}),  # plain: n, then pairs
        ("1\n 3 10 0 13 1 16 2\n", {10: 0, 13: 1, 16: 2}),  # one-sample: 1, n, pairs
        ("1 1 0\n", {1: 0}),  # plain, one pair (odd length)
        ("1\n 1 35 1\n", {35: 1}),  # one-sample, one pair (even length)
        ("0", {}),
        ("1 0\n", {}),
        ("", {}),
    ],
)
def test_evidence_both_forms(text, expected):
    assert parse_evidence(text) == expected


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("2 1 0\n 3\n", 2, "2 observed variables announced"),
        ("2\n 3 1 0 2 1 4 0\n", 2, "several samples are not supported"),
        ("1\n 3 1 0 2 1\n", 2, "3 observed variables announced, which needs 6"),
        ("2 1 0\n 1 x\n", 2, "expected a non-negative integer, got 'x'"),
        ("2 1 0\n 1 1\n", 2, "variable 1 is observed twice"),
    ],
)
def test_evidence_errors_name_the_line(text, line, message):
    with pytest.raises(FormatError, match=message) as info:
        parse_evidence(text, "e.evid")
    assert info.value.line == line and str(info.value).startswith(f"e.evid:{line}:")


def test_evidence_round_trip_and_names():
    ev = {4: 1, 0: 2}
    assert parse_evidence(format_evidence(ev)) == ev
    graph = read_graph(DATA / "MAR" / "Grids_11.uai.gz")
    assert evidence_by_name(graph, {3: 1}) == {"x3": 1}
    with pytest.raises(FormatError, match="variable index 100 is out of range"):
        evidence_by_name(graph, {100: 0}, "g.evid")
    with pytest.raises(FormatError, match="value index 2 of variable 3"):
        evidence_by_name(graph, {3: 2}, "g.evid")


def test_results_round_trip_bitwise(tmp_path):
    rng = np.random.default_rng(0)
    marginals = [rng.dirichlet(np.ones(k)) for k in (2, 3, 5)]
    write_result(tmp_path / "a.MAR", "MAR", marginals=marginals)
    back = read_result(tmp_path / "a.MAR")
    assert back.task == "MAR"
    for a, b in zip(marginals, back.marginals):
        np.testing.assert_array_equal(a, b)
    for value in (-17.21549406998956, 758.326, -math.inf):
        assert parse_result(format_result("PR", log10_z=value)).log10_z == value
    assert parse_result(format_result("MAP", assignment=[0, 3, 1])).assignment == (0, 3, 1)


def test_older_results_with_a_sample_count_are_read():
    assert parse_result("MAR\n1\n2 2 0.25 0.75 1 1.0\n").marginals[0].tolist() == [0.25, 0.75]
    assert parse_result("MAP\n1\n3 0 1 1\n").assignment == (0, 1, 1)
    assert parse_result("PR\n1\n-3.5\n").log10_z == -3.5


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("MARX\n1 2 0.5 0.5\n", 1, "expected the header MAR, PR or MAP"),
        ("MAR\n2 2 0.5 0.5\n 2 0.1\n", 3, "unexpected end of file"),
        ("MAR\n1 2 0.5 abc\n", 2, "a probability of variable 0"),
        ("PR\nnan\n", 2, "log10 Z"),
        ("MAP\n2 0 1 7\n", 2, "unexpected '7'"),
    ],
)
def test_result_errors_name_the_line(text, line, message):
    with pytest.raises(FormatError, match=message) as info:
        parse_result(text, "r.out")
    assert info.value.line == line


def test_result_writer_refuses_bad_values():
    with pytest.raises(ValueError, match="marginal of variable 1"):
        format_result("MAR", marginals=[np.array([0.5, 0.5]), np.array([np.nan, 1.0])])
    with pytest.raises(ValueError, match="PR needs a log10 Z"):
        format_result("PR", log10_z=math.nan)
    with pytest.raises(ValueError, match="unknown task"):
        format_result("MMAP", assignment=[0])


@pytest.mark.parametrize("task", ["MAR", "PR", "MAP"])
def test_every_committed_file_reads(task):
    """The published files of each task: model, evidence and solution agree in size."""
    models = sorted((DATA / task).glob("*.uai.gz"))
    assert models, f"no {task} problems in {DATA / task}"
    for model in models:
        stem = model.with_suffix("")  # X.uai
        text = gzip.decompress(model.read_bytes()).decode()
        n = int(text.split()[1])
        evidence = read_evidence(Path(f"{stem}.evid"))
        assert all(0 <= v < n for v in evidence)
        result = read_result(Path(f"{stem}.{task}"))
        assert result.task == task
        if task == "MAR":
            assert len(result.marginals) == n
        if task == "MAP":
            assert len(result.assignment) == n
