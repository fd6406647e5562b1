"""benchmarks/suite_cpu.py: the plugin records a real pytest run's tests; the report ranks
modules and tests by CPU."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_plugin_records_each_test_and_the_report_ranks_by_cpu(tmp_path):
    (tmp_path / "test_busy.py").write_text(
        "import subprocess, sys\n"
        "def test_spins():\n"
        "    sum(i * i for i in range(1_000_000))\n"
        "def test_waits_for_a_child():\n"
        "    subprocess.run([sys.executable, '-c', 'sum(i * i for i in range(1_000_000))'],"
        " check=True)\n"
        "def test_idle():\n"
        "    pass\n"
    )
    prefix = tmp_path / "cpu"
    # not this run's xdist worker: the inner run names its file by PYTEST_XDIST_WORKER
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST_")}
    env |= {"PYTHONPATH": str(ROOT / "benchmarks"), "SUITE_CPU_OUT": str(prefix)}
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "suite_cpu", "-q", "-p", "no:cacheprovider",
         "test_busy.py"],
        cwd=tmp_path, env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    rows = {r[0]: r for r in json.loads((tmp_path / "cpu.main.json").read_text())}
    assert sorted(rows) == [
        f"test_busy.py::test_{n}" for n in ("idle", "spins", "waits_for_a_child")
    ]
    spins, child, idle = (
        rows[f"test_busy.py::test_{n}"] for n in ("spins", "waits_for_a_child", "idle")
    )
    assert spins[2] > 0.02 and spins[3] == 0.0  # its own CPU, no child
    assert child[3] > 0.02  # the subprocess's CPU counts as the test's children's
    assert idle[2] < spins[2]
    report = subprocess.run(
        [sys.executable, "benchmarks/suite_cpu.py", str(prefix), "--top", "2"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert report.startswith("3 tests: CPU ")
    tests = report.split("test\n", 1)[1].splitlines()
    assert len(tests) == 2 and not any("test_idle" in line for line in tests)
    missing = subprocess.run(
        [sys.executable, "benchmarks/suite_cpu.py", str(tmp_path / "none")],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    assert missing.returncode != 0 and "SUITE_CPU_OUT" in missing.stderr
