"""`make bench`'s goal table: records written by bench scripts, the exit status of goals.py."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def _python(code_or_args: list[str], out: Path) -> subprocess.CompletedProcess:
    # run in benchmarks/, as `python benchmarks/bench_x.py` does: its siblings import
    env = {**os.environ, "GAITGRAPH_BENCH_OUT": str(out)}
    return subprocess.run(
        [sys.executable, *code_or_args], cwd=BENCHMARKS, env=env, capture_output=True, text=True
    )


def _record(out: Path, *calls: str) -> None:
    code = "from goal_report import record_goal\n" + "\n".join(calls)
    r = _python(["-c", code], out)
    assert r.returncode == 0, r.stderr


def test_a_met_goal_passes_and_the_table_shows_it(tmp_path):
    _record(tmp_path, "record_goal('speed', 3.0, 'ms', 5.0, '<=')")
    (record,) = [json.loads(p.read_text()) for p in tmp_path.glob("*.json")]
    assert record["met"] is True and record["measured"] == 3.0 and record["limit"] == 5.0
    r = _python(["goals.py"], tmp_path)
    assert r.returncode == 0, r.stderr
    # no reference: the absolute verdict decides, the ratio's columns are empty
    assert "| speed | 3 ms | <= 5 ms | yes | — | — | — | — | yes |" in r.stdout


def test_one_missed_goal_fails_the_run(tmp_path):
    _record(
        tmp_path,
        "record_goal('speed', 3.0, 'ms', 5.0, '<=')",
        "record_goal('factor', 30.0, 'x', 40.0, '>=')",
        "record_goal('nan figure', float('nan'), 'MB', 1.0, '<=')",
    )
    r = _python(["goals.py"], tmp_path)
    assert r.returncode == 1
    assert "| factor | 30 x | >= 40 x | NO | — | — | — | — | NO |" in r.stdout
    assert "| nan figure | n/a MB | <= 1 MB | NO | — | — | — | — | NO |" in r.stdout
    assert "2 of 3 missed" in r.stderr


def test_a_script_that_recorded_nothing_or_no_goal_at_all_fails(tmp_path):
    assert _python(["goals.py"], tmp_path).returncode == 1  # empty folder
    _record(tmp_path, "record_goal('speed', 3.0, 'ms', 5.0, '<=')")
    r = _python(["goals.py", "--expect", "bench_missing.py"], tmp_path)
    assert r.returncode == 1 and "bench_missing.py recorded no goal" in r.stderr


def test_recording_the_same_goal_again_replaces_it(tmp_path):
    _record(tmp_path, "record_goal('speed', 9.0, 'ms', 5.0, '<=')")
    _record(tmp_path, "record_goal('speed', 3.0, 'ms', 5.0, '<=')")
    assert len(list(tmp_path.glob("*.json"))) == 1
    assert _python(["goals.py"], tmp_path).returncode == 0


def test_a_bad_comparison_is_refused(tmp_path):
    code = "from goal_report import record_goal\nrecord_goal('x', 1.0, 'ms', 2.0, '<')"
    r = _python(["-c", code], tmp_path)
    assert r.returncode == 1 and "comparison must be one of" in r.stderr


def test_a_ratio_to_a_reference_decides_met_and_the_absolute_verdict_is_kept(tmp_path):
    # a slow machine: 33 ms misses 10 ms, but 33 / 1650 = 0.02 holds <= 0.025
    _record(
        tmp_path,
        "record_goal('slow tp', 33.0, 'ms', 10.0, '<=', reference=1650.0,"
        " reference_name='numpy ref', ratio_limit=0.025)",
        # a fast machine whose ratio fails: 8 ms meets 10 ms, 8 / 100 does not hold
        "record_goal('fast tp', 8.0, 'ms', 10.0, '<=', reference=100.0,"
        " reference_name='numpy ref', ratio_limit=0.025)",
        "record_goal('loop', 30.0, 'x', 40.0, '>=', reference=33.0,"
        " reference_name='physics', ratio_limit=0.85)",
    )
    records = {r["goal"]: r for r in (json.loads(p.read_text()) for p in tmp_path.glob("*.json"))}
    slow, fast, loop = records["slow tp"], records["fast tp"], records["loop"]
    assert slow["met_absolute"] is False and slow["met_ratio"] is True and slow["met"] is True
    assert slow["ratio"] == 33.0 / 1650.0 and slow["reference"] == 1650.0
    assert slow["reference_name"] == "numpy ref" and slow["ratio_limit"] == 0.025
    assert fast["met_absolute"] is True and fast["met_ratio"] is False and fast["met"] is False
    assert loop["ratio"] == 30.0 / 33.0 and loop["met_ratio"] is True and loop["met"] is True
    r = _python(["goals.py"], tmp_path)
    assert r.returncode == 1 and "1 of 3 missed" in r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("machine speed: pure Python ")
    seconds = [float(w) for w in re.findall(r"(\d+\.\d+) s", lines[0])]
    assert len(seconds) == 4 and all(t > 0 for t in seconds)  # CPU and wall, both workloads
    header = next(line for line in lines if line.startswith("| goal"))
    assert [c.strip() for c in header.strip("|").split("|")][3:8] == [
        "met (absolute)",
        "reference (same run)",
        "ratio",
        "ratio goal",
        "met (ratio)",
    ]
    rows = {line.split("|")[1].strip(): line for line in lines if line.startswith("| ")}
    assert rows["slow tp"] == (
        "| slow tp | 33 ms | <= 10 ms | NO | numpy ref: 1650 ms | 0.02 | <= 0.025 "
        "| yes | yes | -c |"
    )
    assert rows["fast tp"] == (
        "| fast tp | 8 ms | <= 10 ms | yes | numpy ref: 100 ms | 0.08 | <= 0.025 | NO | NO | -c |"
    )
    assert rows["loop"] == (
        "| loop | 30 x | >= 40 x | NO | physics: 33 x | 0.909 | >= 0.85 | yes | yes | -c |"
    )


def test_a_reference_without_a_ratio_goal_or_a_bad_reference_is_refused_or_missed(tmp_path):
    code = (
        "from goal_report import record_goal\n"
        "record_goal('x', 1.0, 'ms', 2.0, '<=', reference=3.0, reference_name='r')"
    )
    r = _python(["-c", code], tmp_path)
    assert r.returncode == 1 and "must be given together" in r.stderr
    code = (
        "from goal_report import record_goal\n"
        "record_goal('x', 1.0, 'ms', 2.0, '<=', reference=3.0, reference_name='r',"
        " ratio_limit=-1.0)"
    )
    r = _python(["-c", code], tmp_path)
    assert r.returncode == 1 and "ratio_limit must be a positive" in r.stderr
    # a reference of zero gives no ratio: missed, although the absolute goal holds
    _record(
        tmp_path,
        "record_goal('zero ref', 1.0, 'ms', 2.0, '<=', reference=0.0, reference_name='r',"
        " ratio_limit=0.5)",
    )
    (record,) = [json.loads(p.read_text()) for p in tmp_path.glob("*.json")]
    assert record["ratio"] is None and record["met_ratio"] is False and record["met"] is False
    assert record["met_absolute"] is True
