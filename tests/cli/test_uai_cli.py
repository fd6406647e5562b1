"""gaitgraph infer on UAI tasks: --evidence-file, --query pr, --write-result, errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from pgm.formats import read_result

DATA = Path(__file__).parents[1] / "data" / "uai2014"
TINY = "MARKOV\n2\n2 2\n2\n1 0\n2 0 1\n\n2\n 0.2 0.8\n\n4\n 0.9 0.1\n 0.3 0.7\n"


@pytest.fixture
def tiny(tmp_path):
    (tmp_path / "tiny.uai").write_text(TINY)
    (tmp_path / "tiny.uai.evid").write_text("1\n 1 1 0\n")  # one-sample form: x1 = 0
    return tmp_path / "tiny.uai"


def test_marginals_with_an_evidence_file_say_their_method(cli_main, tiny, tmp_path):
    out_file = tmp_path / "tiny.MAR"
    code, out, err = cli_main(
        "infer", "--graph", str(tiny), "--evidence-file", f"{tiny}.evid",
        "--query", "marginals", "--write-result", str(out_file), "--json",
    )  # fmt: skip
    assert code == 0, err
    o = json.loads(out)
    p = 0.2 * 0.9 / (0.2 * 0.9 + 0.8 * 0.3)
    assert o["marginals"]["x0"]["0"] == pytest.approx(p, abs=1e-12)
    assert "x1" not in o["marginals"] and o["evidence"] == {"x1": 0}
    assert o["method"] == "contract" and o["exact"] is True
    assert o["log_partition"] == pytest.approx(math.log(0.2 * 0.9 + 0.8 * 0.3))
    written = read_result(out_file)
    assert written.marginals[0][0] == pytest.approx(p, abs=1e-12)
    assert written.marginals[1].tolist() == [1.0, 0.0]  # the observed variable


def test_pr_and_map_results_are_written_in_the_competition_format(cli_main, tmp_path):
    model = DATA / "PR" / "Pedigree_11.uai.gz"
    evid = DATA / "PR" / "Pedigree_11.uai.evid"
    code, out, err = cli_main(
        "infer", "--graph", str(model), "--evidence-file", str(evid), "--query", "pr",
        "--write-result", str(tmp_path / "p.PR"), "--json",
    )  # fmt: skip
    assert code == 0, err
    o = json.loads(out)
    assert o["log10_partition"] == pytest.approx(-17.2155, abs=1e-3)
    assert o["log_partition"] == pytest.approx(o["log10_partition"] * math.log(10))
    assert read_result(tmp_path / "p.PR").log10_z == pytest.approx(o["log10_partition"])
    model = DATA / "MAP" / "Promedas_70.uai.gz"
    code, out, err = cli_main(
        "infer", "--graph", str(model), "--evidence-file",
        str(DATA / "MAP" / "Promedas_70.uai.evid"), "--query", "map",
        "--write-result", str(tmp_path / "p.MAP"),
    )  # fmt: skip
    assert code == 0, err
    assert "MAP (contract, exact)" in out
    assert len(read_result(tmp_path / "p.MAP").assignment) == 534


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--backend", "beam"], "answered by exact contraction"),
        (["--evidence", "x0=1"], "not both"),
        (["--option", "width=3"], "no option 'width'"),
        (["--top-k", "3", "--query", "map"], "use --top-k 1"),
    ],
)
def test_mistakes_exit_2_with_one_line(cli_main, tiny, extra, message):
    code, out, err = cli_main(
        "infer", "--graph", str(tiny), "--evidence-file", f"{tiny}.evid", *extra
    )  # fmt: skip
    assert code == 2 and message in err and "Traceback" not in err


def test_a_bad_evidence_file_names_its_line(cli_main, tiny):
    Path(f"{tiny}.evid").write_text("2 1 0\n 1 x\n")
    code, _, err = cli_main("infer", "--graph", str(tiny), "--evidence-file", f"{tiny}.evid")
    assert code == 2 and "tiny.uai.evid:2:" in err
    Path(f"{tiny}.evid").write_text("1 5 0\n")
    code, _, err = cli_main("infer", "--graph", str(tiny), "--evidence-file", f"{tiny}.evid")
    assert code == 2 and "variable index 5 is out of range" in err


def test_beyond_the_budget_exact_is_refused_with_the_width(cli_main):
    # CSP_12 needs 27 MB (width 19) and gets 100 kB: the same refusal as Grids_26's (width
    # 46, still refused by make bench's bench_uai.py): 1.7 s instead of 5.2 s (docs/testing.md)
    model = DATA / "PR" / "CSP_12.uai.gz"
    code, _, err = cli_main(
        "infer", "--graph", str(model), "--query", "pr", "--option", "memory_budget=100000",
        "--option", "method=exact",
    )  # fmt: skip
    assert code == 2 and "contraction at width" in err and "memory budget" in err


def test_beyond_the_budget_auto_answers_approximately_and_says_so(cli_main, tmp_path):
    import json
    import warnings

    from pgm.infer.loopy_bp import BPConvergenceWarning

    model = DATA / "PR" / "CSP_12.uai.gz"  # exact within the default budget, not in 100 kB
    exact_code, exact_out, _ = cli_main("infer", "--graph", str(model), "--query", "pr", "--json")
    exact = json.loads(exact_out)
    assert exact_code == 0 and exact["exact"] is True and exact["method"] == "contract"
    with warnings.catch_warnings():  # loopy BP may not converge here: it warns, never silent
        warnings.simplefilter("ignore", BPConvergenceWarning)
        code, out, err = cli_main(
            "infer", "--graph", str(model), "--query", "pr", "--option", "memory_budget=100000",
            "--json", "--write-result", str(tmp_path / "g.PR"),
        )  # fmt: skip
    assert code == 0, err
    answer = json.loads(out)
    assert answer["exact"] is False and answer["method"] != "contract"
    # the weighted mini-bucket bound is an upper bound on the exact log Z; the sampling's
    # lower bound (95 %) is below it and, here, below the exact value too
    assert answer["upper_bound"] >= exact["log_partition"] - 1e-9
    assert answer["lower_bound"] <= exact["log_partition"] <= answer["upper_bound"] + 1e-9
    assert answer["lower_bound_confidence"] == 0.95
    assert (tmp_path / "g.PR").is_file()
