"""UAI models, evidence and marginals against the UAI 2014 reference solutions (issue 22).

The committed subset (tests/data/uai2014, provenance in its README) read with
pgm.formats and answered by pgm.infer.uai_task.solve (exact contraction): MAR within a
Hellinger distance of 1e-6 of the published marginals, PR within 1e-3 of the published
log10 Z (the files have 3-4 decimals), MAP at least as good as the published assignment
(an anytime solver's). A fast part of the set runs here; benchmarks/bench_uai.py runs all
of it. relational_3's published references are wrong (SPEC §5.2): it is checked against
an independent variable elimination instead. pyAgrum answers side by side.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pgm
from pgm.formats import evidence_by_name, read_evidence, read_graph, read_result
from pgm.infer.uai_task import solve
from pgm.tables import evaluate

DATA = Path(__file__).parents[1] / "data" / "uai2014"


def _problem(task: str, name: str):
    stem = DATA / task / f"{name}.uai"
    graph = read_graph(Path(f"{stem}.gz"))
    return graph, read_evidence(Path(f"{stem}.evid")), read_result(Path(f"{stem}.{task}"))


def _hellinger(p: np.ndarray, q: np.ndarray) -> float:
    return float(np.sqrt(0.5 * np.sum((np.sqrt(p) - np.sqrt(q)) ** 2)))


@pytest.mark.parametrize(
    "name", ["Pedigree_11", "Promedus_24", "CSP_12", "Grids_12", "Segmentation_12"]
)
def test_uai2014_mar_equals_the_reference_marginals(name):
    graph, evidence, reference = _problem("MAR", name)
    answer = solve(graph, evidence, "MAR")
    assert answer.exact and answer.method == "contract"
    assert len(answer.marginals) == len(reference.marginals) == len(graph.variables)
    worst = 0.0
    for v, (p, q) in enumerate(zip(answer.marginals, reference.marginals)):
        if v in evidence:  # a point mass on the observed value, as the reference writes it
            assert p[evidence[v]] == 1.0 and q[evidence[v]] == 1.0
            continue
        worst = max(worst, _hellinger(p, q / q.sum()))
    assert worst <= 1e-6


@pytest.mark.parametrize("name", ["Pedigree_11", "Promedus_24", "CSP_12", "2bitcomp_5.cnf"])
def test_uai2014_pr_equals_the_reference_log10_z(name):
    graph, evidence, reference = _problem("PR", name)
    answer = solve(graph, evidence, "PR")
    assert abs(answer.log10_z - reference.log10_z) <= 1e-3


def test_uai2014_relational_3_agrees_with_an_independent_elimination_not_its_reference():
    graph, evidence, reference = _problem("PR", "relational_3")
    answer = solve(graph, evidence, "PR")
    named = evidence_by_name(graph, evidence)
    elimination = pgm.log_partition(graph, evidence=named, method="exact") / math.log(10)
    assert answer.log10_z == pytest.approx(elimination, abs=1e-9)
    assert answer.log10_z == pytest.approx(376.7166, abs=1e-3)
    assert reference.log10_z == pytest.approx(758.326)  # the published value (wrong)


@pytest.mark.parametrize("name", ["Promedas_70", "Segmentation_12"])
def test_uai2014_map_is_at_least_the_reference_assignment(name):
    graph, evidence, reference = _problem("MAP", name)
    answer = solve(graph, evidence, "MAP")
    tables = evaluate(graph, None)
    ours = float(tables.score(np.array([answer.assignment]))[0])
    theirs = float(tables.score(np.array([reference.assignment]))[0])
    assert ours == pytest.approx(answer.log_value, abs=1e-9)  # the value it reports
    assert all(answer.assignment[v] == x for v, x in evidence.items())
    assert ours >= theirs - 1e-9
    if name == "Promedas_70":
        assert ours == pytest.approx(theirs, abs=1e-9)


@pytest.mark.parametrize("name", ["Grids_12", "Promedus_24"])
def test_uai2014_marginals_equal_pyagrum_side_by_side(name):
    gum = pytest.importorskip("pyagrum")
    from pgm.interop_pyagrum import to_pyagrum_mrf

    graph, evidence, _ = _problem("MAR", name)
    answer = solve(graph, evidence, "MAR")
    mrf = to_pyagrum_mrf(graph)  # held: the inference keeps a bare pointer to it
    inference = gum.ShaferShenoyMRFInference(mrf)
    names = graph.variable_names
    inference.setEvidence({names[v]: x for v, x in evidence.items()})
    inference.makeInference()
    for v, p in enumerate(answer.marginals):
        if v not in evidence:
            np.testing.assert_allclose(inference.posterior(names[v]).toarray(), p, atol=1e-12)


def test_pyagrum_own_uai_reader_reads_markov_tables_transposed(tmp_path):
    """Why the side-by-side builds pyAgrum's model from our tables (pgm.interop_pyagrum)."""
    gum = pytest.importorskip("pyagrum")
    text = "MARKOV\n2\n2 2\n2\n1 0\n2 0 1\n\n2\n 0.2 0.8\n\n4\n 0.9 0.1\n 0.3 0.7\n"
    (tmp_path / "tiny.uai").write_text(text)
    ours = solve(read_graph(tmp_path / "tiny.uai"), {1: 0}, "MAR").marginals[0][0]
    assert ours == pytest.approx(0.2 * 0.9 / (0.2 * 0.9 + 0.8 * 0.3))
    mrf = gum.loadMRF(str(tmp_path / "tiny.uai"))  # held, as above
    inference = gum.ShaferShenoyMRFInference(mrf)
    inference.setEvidence({"1": 0})
    inference.makeInference()
    theirs = float(inference.posterior("0").toarray()[0])
    assert theirs == pytest.approx(0.2 * 0.9 / (0.2 * 0.9 + 0.8 * 0.1), abs=1e-6)  # transposed
