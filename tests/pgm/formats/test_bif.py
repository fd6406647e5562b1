"""BIF reading: the shipped networks against pgmpy's reader, the grammar, and errors by line."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from pgm import SpecError, score
from pgm.formats import (
    FormatError,
    load_network,
    network_format,
    parse_bif,
    read_bif,
    read_graph,
)

SMALL = """\
// a comment
network "tiny" { property "author = us" ; }
variable rain { type discrete [ 2 ] { no, yes }; property "p" ; }
variable "wet grass" { type discrete [3] { dry, damp, "soaked/through" }; }
/* a block
   comment */
variable sprinkler { type discrete [ 2 ] { off on }; }
probability ( rain ) { table 0.8, 0.2; }
probability ( sprinkler | rain ) { (no) 0.6, 0.4; default 0.99 0.01; }
probability ( "wet grass" | rain, sprinkler ) {
  table 1.0, 0.1, 0.2, 0.05,
        0.0, 0.5, 0.3, 0.15,
        0.0, 0.4, 0.5, 0.8;
}
"""


def _pgmpy_model(name: str):
    pytest.importorskip("pgmpy")
    from pgmpy.readwrite import BIFReader

    path = resources.files("pgm").joinpath("data", f"{name}.bif")
    return BIFReader(str(path)).get_model()


@pytest.mark.parametrize("name", ["asia", "alarm"])
def test_shipped_networks_match_pgmpys_reading(name):
    graph = load_network(name)
    model = _pgmpy_model(name)
    assert list(graph.variable_names) == [str(n) for n in model.nodes()]
    assert len(graph.factors) == len(model.get_cpds()) == len(graph.variables)
    for cpd in model.get_cpds():
        child = cpd.variable
        parents = list(cpd.variables[1:])
        factor = graph.factor(f"P({child} | {', '.join(parents)})" if parents else f"P({child})")
        assert list(factor.scope) == [child, *parents]
        for v in factor.scope:
            assert list(graph.variable(v).values) == list(cpd.state_names[v])
        expected = np.asarray(cpd.values, dtype=np.float64).reshape(factor.log_potential.shape)
        with np.errstate(divide="ignore"):
            np.testing.assert_array_equal(factor.log_potential, np.log(expected))


def test_asia_holds_hard_zeros_and_scores_like_the_product_of_its_cpts():
    asia = load_network("asia")
    either = asia.factor("P(either | lung, tub)")
    # P(either = yes | lung = no, tub = no) = 0 is a hard zero, not a floored number
    assert either.log_potential[0, 1, 1] == -np.inf
    assert either.log_potential[1, 1, 1] == 0.0
    assignment = {v: "no" for v in asia.variable_names}
    expected = np.log([0.99, 0.99, 0.5, 0.99, 0.7, 1.0, 0.95, 0.9]).sum()
    assert score(asia, assignment) == pytest.approx(expected, abs=1e-12)
    assert score(asia, {**assignment, "either": "yes"}) == -np.inf


def test_the_grammar_comments_quotes_properties_default_and_full_tables():
    g = parse_bif(SMALL)
    assert g.variable_names == ("rain", "wet grass", "sprinkler")
    assert g.variable("wet grass").values == ("dry", "damp", "soaked/through")
    assert g.variable("sprinkler").values == ("off", "on")  # states without commas
    np.testing.assert_array_equal(
        g.factor("P(sprinkler | rain)").log_potential, np.log([[0.6, 0.99], [0.4, 0.01]])
    )
    wet = np.exp(g.factor("P(wet grass | rain, sprinkler)").log_potential)
    assert wet.shape == (3, 2, 2)
    # 'table' is C order over (child, parents...): the last parent varies fastest
    np.testing.assert_allclose(wet[:, 1, 0], [0.2, 0.3, 0.5])
    np.testing.assert_allclose(wet[:, 0, 1], [0.1, 0.5, 0.4])
    assert g.factor("P(wet grass | rain, sprinkler)").log_potential[1, 0, 0] == -np.inf


def test_read_graph_picks_the_reader_by_suffix(tmp_path):
    (tmp_path / "small.bif").write_text(SMALL)
    assert read_graph(tmp_path / "small.bif").variable_names == ("rain", "wet grass", "sprinkler")
    import gzip

    (tmp_path / "small.bif.gz").write_bytes(gzip.compress(SMALL.encode()))
    assert len(read_graph(tmp_path / "small.bif.gz").factors) == 3
    with pytest.raises(SpecError, match=r"unknown format '\.net'"):
        read_graph(tmp_path / "small.net")
    with pytest.raises(FileNotFoundError):
        read_bif(tmp_path / "absent.bif")


@pytest.mark.parametrize(
    ("name", "kind"),
    [("a.bif", ".bif"), ("a.BIF.GZ", ".bif"), ("a.v2.uai.gz", ".uai"), ("a.uai", ".uai"),
     ("a.json", None), ("a.json.gz", None), ("a.gz", None), ("bif", None)],
)  # fmt: skip
def test_network_format_is_the_suffix_rule_of_read_graph(name, kind):
    assert network_format(name) == kind
    with pytest.raises(SpecError, match="unknown network 'cancer'; shipped networks: alarm, asia"):
        load_network("cancer")


def _broken(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


MALFORMED = {  # SMALL's lines: 8 = probability ( rain ), 9 = sprinkler, 10-14 = wet grass
    "missing-brace": (
        _broken(SMALL, "probability ( rain ) { table 0.8, 0.2; }", "probability ( rain ) table"),
        8,
        "expected '{'",
    ),
    "unclosed-block": (SMALL.rstrip()[:-1], 14, "unexpected end of file"),
    "wrong-table-length": (
        _broken(SMALL, "table 0.8, 0.2;", "table 0.8, 0.1, 0.1;"),
        8,
        r"table has 3 numbers, expected 2",
    ),
    "wrong-row-length": (_broken(SMALL, "(no) 0.6, 0.4;", "(no) 0.6;"), 9, "1 numbers, expected 2"),
    "unknown-variable": (
        _broken(SMALL, "( sprinkler | rain )", "( sprinkler | snow )"),
        9,
        "unknown variable 'snow'",
    ),
    "unknown-state": (_broken(SMALL, "(no) 0.6", "(maybe) 0.6"), 9, "'maybe' is not a state"),
    "bad-number": (_broken(SMALL, "0.99 0.01", "0.99 0.x1"), 9, "bad number '0.x1'"),
    "nan": (_broken(SMALL, "table 0.8, 0.2", "table nan, 0.2"), 8, "bad number 'nan'"),
    "negative": (_broken(SMALL, "table 0.8, 0.2", "table 0.8, -0.2"), 8, "negative probability"),
    "state-count": (_broken(SMALL, "[3] { dry", "[4] { dry"), 4, "declares 4 states, lists 3"),
    "no-default": (_broken(SMALL, " default 0.99 0.01;", ""), 9, r"no row for \(yes\)"),
    "no-probability": (
        _broken(SMALL, "probability ( rain ) { table 0.8, 0.2; }", ""),
        3,
        "variable 'rain' has no probability block",
    ),
    "twice": (SMALL + "probability ( rain ) { table 0.5, 0.5; }\n", 15, "second probability"),
    "stray-word": (_broken(SMALL, "// a comment", "bogus"), 1, "expected 'network'"),
    "open-comment": (SMALL + "/* never closed\n", 15, "unterminated /\\* comment"),
}


@pytest.mark.parametrize(("text", "line", "match"), MALFORMED.values(), ids=MALFORMED.keys())
def test_malformed_files_name_the_file_and_line(tmp_path, text, line, match):
    path = tmp_path / "net.bif"
    path.write_text(text)
    with pytest.raises(FormatError, match=match) as info:
        read_bif(path)
    assert info.value.line == line
    assert str(info.value).startswith(f"{path}:{line}: ")
    assert isinstance(info.value, SpecError)  # the CLI prints it as one line, exit 2


def test_not_utf8_names_the_line(tmp_path):
    path = tmp_path / "net.bif"
    path.write_bytes(SMALL.encode() + b"variable \xff { }\n")
    with pytest.raises(FormatError, match=r"net\.bif:15: the file is not UTF-8"):
        read_bif(path)


@pytest.mark.parametrize("name", ["asia", "alarm"])
def test_shipped_networks_marginals_match_pyagrum(name):
    # pyAgrum reads the same BIF file with its own parser and answers by its own
    # junction-tree propagation (LazyPropagation): an external reference for our reader
    # and our sum-product elimination together
    gum = pytest.importorskip("pyagrum")
    from pgm import marginals

    path = resources.files("pgm").joinpath("data", f"{name}.bif")
    bn = gum.loadBN(str(path))
    graph = load_network(name)
    assert sorted(bn.names()) == sorted(graph.variable_names)
    rng = np.random.default_rng(3)
    for count in (0, 1, 3):
        chosen = sorted(rng.choice(len(graph.variables), size=count, replace=False))
        evidence = {graph.variables[i].name: graph.variables[i].values[-1] for i in chosen}
        engine = gum.LazyPropagation(bn)
        engine.setEvidence(evidence)
        engine.makeInference()
        got = marginals(graph, evidence=evidence)
        # pyAgrum keeps the file's numbers as float32 (0.01 -> 0.009999999776): the two
        # agree to that rounding (measured: 2e-8 at most), not to float64's
        for v in graph.variables:
            if v.name in evidence:
                continue
            posterior = engine.posterior(v.name)
            want = [posterior[{v.name: str(s)}] for s in v.values]
            np.testing.assert_allclose(got.probs[v.name], want, atol=1e-6, err_msg=v.name)
        if evidence:  # log P(e): the columns sum to 1, so log Z under evidence is it
            assert got.log_partition == pytest.approx(
                np.log(engine.evidenceProbability()), abs=1e-6
            )
