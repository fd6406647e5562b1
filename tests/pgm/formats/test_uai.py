"""UAI reading and writing: exact round trips, hard zeros, and errors by line."""

from __future__ import annotations

import numpy as np
import pytest

from pgm import FactorGraph, NeuralFactor, SpecError, TabularFactor, Variable, score
from pgm.formats import FormatError, format_uai, load_network, parse_uai, read_graph, write_uai

MARKOV = """\
MARKOV
3
2 2 3
3
1 0
2 0 1
2 1 2

2
 0.436 0.564

4
 0.128 0.872
 0.920 0.080

6
 0.210 0.333 0.457
 0.811 0.000 0.189
"""


def _same(a: FactorGraph, b: FactorGraph) -> None:
    assert a.variable_names == b.variable_names
    assert [v.values for v in a.variables] == [v.values for v in b.variables]
    assert [(f.name, f.scope) for f in a.factors] == [(f.name, f.scope) for f in b.factors]
    for fa, fb in zip(a.factors, b.factors):
        np.testing.assert_array_equal(fa.log_potential, fb.log_potential)  # bitwise, -inf too


def test_markov_text_is_read_in_c_order_with_hard_zeros():
    g = parse_uai(MARKOV)
    assert g.variable_names == ("x0", "x1", "x2")
    assert g.variable("x2").values == (0, 1, 2)
    assert [f.name for f in g.factors] == ["f0", "f1", "f2"]
    np.testing.assert_array_equal(
        g.factor("f1").log_potential, np.log([[0.128, 0.872], [0.920, 0.080]])
    )
    assert g.factor("f2").log_potential[1, 1] == -np.inf
    assert score(g, {"x0": 0, "x1": 1, "x2": 1}) == -np.inf


def test_tables_read_all_at_once_equal_tables_read_one_by_one():
    # a table size written "04" and a scope index "01" are valid but not what the
    # all-at-once pass expects: the reading falls back to table by table
    odd = MARKOV.replace("\n4\n", "\n04\n").replace("2 0 1\n", "2 0 01\n")
    assert odd != MARKOV
    _same(parse_uai(odd), parse_uai(MARKOV))


@pytest.mark.parametrize("network", ["MARKOV", "BAYES"])
def test_read_write_read_is_exact(tmp_path, network):
    asia = load_network("asia")
    write_uai(asia, tmp_path / "asia.uai", network=network)
    first = read_graph(tmp_path / "asia.uai")
    write_uai(first, tmp_path / "again.uai", network=network)
    second = read_graph(tmp_path / "again.uai")
    _same(first, second)
    assert (tmp_path / "asia.uai").read_text() == (tmp_path / "again.uai").read_text()
    # the numbers are the BIF file's own decimals, not exp(log(p)) noise
    assert "\n0.01 0.99\n" in (tmp_path / "asia.uai").read_text()
    # and the tables are the BIF tables (same scope order either way), hard zeros included
    for ours, theirs in zip(asia.factors, first.factors):
        np.testing.assert_array_equal(theirs.log_potential, ours.log_potential)
    assert any(np.isneginf(f.log_potential).any() for f in first.factors)


def test_bayes_scopes_put_the_child_last_in_the_file():
    text = format_uai(load_network("asia"), "BAYES")
    lines = text.splitlines()
    assert lines[:3] == ["BAYES", "8", "2 2 2 2 2 2 2 2"]
    # P(either | lung, tub): either is x5, lung x3, tub x1 -> "3 3 1 5"
    assert "3 3 1 5" in lines
    g = parse_uai(text)
    assert g.factors[5].name == "P(x5 | x3, x1)"
    assert g.factors[5].scope == ("x5", "x3", "x1")


def test_markov_round_trip_of_a_graph_with_arbitrary_log_potentials():
    rng = np.random.default_rng(3)
    table = rng.normal(size=(3, 4))
    table[0, 2] = -np.inf
    g = FactorGraph(
        [Variable("a", [0, 1, 2]), Variable("b", [0, 1, 2, 3])],
        [TabularFactor("f0", ["a", "b"], table), TabularFactor("f1", ["b"], rng.normal(size=4))],
    )
    back = parse_uai(format_uai(g))
    np.testing.assert_allclose(back.factor("f0").log_potential, table, rtol=0, atol=1e-15)
    assert back.factor("f0").log_potential[0, 2] == -np.inf
    _same(back, parse_uai(format_uai(back)))


def test_writing_refuses_what_uai_cannot_hold(tmp_path):
    a = Variable("a", [0, 1])
    neural = FactorGraph([a], [NeuralFactor("n", ["a"], hidden=[])])
    with pytest.raises(SpecError, match="factor 'n' is not a table"):
        write_uai(neural, tmp_path / "n.uai")
    huge = FactorGraph([a], [TabularFactor("t", ["a"], [0.0, 800.0])])
    with pytest.raises(SpecError, match=r"factor 't': log-potential 800.0 at \[1\]"):
        write_uai(huge, tmp_path / "h.uai")
    unnormalised = FactorGraph([a], [TabularFactor("t", ["a"], [0.0, 0.0])])
    with pytest.raises(SpecError, match="not a conditional table of 'a'"):
        write_uai(unnormalised, tmp_path / "u.uai", network="BAYES")
    with pytest.raises(SpecError, match="network must be 'MARKOV' or 'BAYES'"):
        write_uai(unnormalised, tmp_path / "u.uai", network="FACTOR")


def _broken(old: str, new: str) -> str:
    assert old in MARKOV
    return MARKOV.replace(old, new, 1)


MALFORMED = {
    "preamble": (_broken("MARKOV", "MRF"), 1, "expected MARKOV or BAYES"),
    "card": (_broken("2 2 3", "2 x 3"), 3, r"domain size of x1 \(an integer\), got 'x'"),
    "scope-index": (_broken("2 1 2\n", "2 1 7\n"), 7, "a variable of factor 2 must be 0..2"),
    "repeated-scope": (_broken("2 1 2\n", "2 1 1\n"), 7, "appears twice"),
    "wrong-table-length": (_broken("\n4\n", "\n5\n"), 12, "the table has 5 entries.*needs 4"),
    "bad-number": (_broken("0.920", "0.9.2"), 14, "factor 1: bad number '0.9.2'"),
    "inf": (_broken("0.920", "inf"), 14, "bad number 'inf'"),
    "negative": (_broken("0.189", "-0.189"), 18, "negative potential -0.189"),
    "truncated": (MARKOV.rsplit("0.811", 1)[0], 18, "expected 6 numbers, the file ends after 3"),
    "trailing": (MARKOV + "0.5\n", 19, "unexpected '0.5' after the last table"),
}


@pytest.mark.parametrize(("text", "line", "match"), MALFORMED.values(), ids=MALFORMED.keys())
def test_malformed_files_name_the_file_and_line(tmp_path, text, line, match):
    path = tmp_path / "net.uai"
    path.write_text(text)
    with pytest.raises(FormatError, match=match) as info:
        read_graph(path)
    assert info.value.line == line
    assert str(info.value).startswith(f"{path}:{line}: ")


def test_bayes_file_with_two_tables_for_one_child_is_an_error():
    text = "BAYES\n2\n2 2\n2\n1 0\n2 1 0\n2\n0.5 0.5\n4\n0.5 0.5 0.5 0.5\n"
    with pytest.raises(FormatError, match=r"<string>:6: factor 1: x0 is the child of factors 0"):
        parse_uai(text)
