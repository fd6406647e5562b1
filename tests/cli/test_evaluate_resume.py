"""``gaitgraph evaluate`` interrupted by a real signal, resumed, and compared with an
uninterrupted run (issue 10 §1), on the real simulator: 8 short episodes (baseline and
proposed, a 1.5 m path, flat and non-flat, 2 repeats, 4 s time limit).

The signal tests run the command as a subprocess in its own process group and signal
the whole group, as a terminal's Ctrl-C does; the other commands run in this process
(``gaitgraph.cli.main``), which spares each one the seconds of importing torch."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: A hang guard, not the budget: SPEC §9's "SIGINT to exit <= 5 s" is measured by
#: benchmarks/interrupt_resume.py; on a loaded 2-core CI machine ray's shutdown alone
#: has taken 5-7 s, so a timed bound here would fail for the load, not for a hang.
EXIT_GUARD_S = 30.0

ROOT = Path(__file__).resolve().parents[2]
EPISODES = 8


def _command(config: Path, path_file: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "gaitgraph.cli", "evaluate", "--config", str(config),
            "--path-file", str(path_file), "--out", str(out), *extra]  # fmt: skip


def _evaluate(cli_main, config, path_file, out, *extra) -> tuple[int, str, str]:
    return cli_main(*_command(config, path_file, out, *extra)[3:])


@pytest.fixture(scope="module")
def protocol(tmp_path_factory, cli_main):
    """The tiny protocol's config, path and an uninterrupted serial run of it."""
    root = tmp_path_factory.mktemp("resume")
    config = root / "tiny.toml"
    config.write_text(
        '[evaluate]\ncontrollers = ["baseline", "proposed"]\nterrains = ["flat", "nonflat"]\n'
        'repeats = 2\nseed = 3\nexecutor = "serial"\ntime_limit_s = 4.0\n'
    )
    path_file = root / "short.csv"
    path_file.write_text("x,y\n0,0\n0.5,0.02\n1.0,0.08\n1.5,0.18\n")
    reference = root / "reference"
    code, _, err = _evaluate(cli_main, config, path_file, reference)
    assert code == 0, err
    return config, path_file, reference


def _lines(out: Path) -> list[str]:
    return sorted((out / "episodes.jsonl").read_text().splitlines())


def _cells(out: Path) -> list:
    return json.loads((out / "cells.json").read_text())["cells"]


def _assert_same_as_reference(out: Path, reference: Path) -> None:
    assert _lines(out) == _lines(reference)
    for name in ("table1.md", "table1.csv"):
        assert (out / name).read_text() == (reference / name).read_text()
    assert _cells(out) == _cells(reference)


def _interrupt(command: list[str], out: Path, signum: int, after: int):
    """Start ``command`` in its own process group, send ``signum`` to the whole group
    (as a terminal's Ctrl-C does) once ``after`` episodes are saved; return the process,
    its stderr and the seconds from the signal to its exit."""
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    episodes = out / "episodes.jsonl"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and process.poll() is None:
        if episodes.is_file() and episodes.read_text().count("\n") >= after:
            break
        time.sleep(0.02)
    assert process.poll() is None, "the run ended before it could be interrupted"
    sent = time.monotonic()
    os.killpg(process.pid, signum)
    _, stderr = process.communicate(timeout=60)
    return process, stderr, time.monotonic() - sent


def _group_is_gone(pgid: int, timeout_s: float = EXIT_GUARD_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize(
    "executor, signum, code",
    [("serial", signal.SIGTERM, 143), ("process", signal.SIGINT, 130)],
    ids=["serial-sigterm", "process-sigint"],
)  # fmt: skip
def test_an_interrupted_evaluation_keeps_its_episodes_and_resumes(
    cli_main, protocol, tmp_path, executor, signum, code
):
    config, path_file, reference = protocol
    out = tmp_path / "run"
    # one worker: its group is signalled and must be gone as with more, and each worker
    # is a fresh interpreter importing torch (the pool of several: test_runner.py)
    command = _command(config, path_file, out, "--executor", executor, "--workers", "1")
    process, stderr, exit_s = _interrupt(command, out, signum, after=2)
    assert process.returncode == code, stderr
    # multiprocessing's resource tracker outlives the command and shares its stderr: a
    # pool's semaphores not unlinked before os._exit were reported here (issue 22)
    assert "leaked" not in stderr, stderr
    assert exit_s < EXIT_GUARD_S
    assert _group_is_gone(process.pid), "worker processes outlived the command"
    ours = [line for line in stderr.splitlines() if line.startswith("gaitgraph:")]
    assert len(ours) == 1, stderr
    saved = (out / "episodes.jsonl").read_text().splitlines()
    assert 2 <= len(saved) < EPISODES
    assert all(json.loads(line)["controller"] for line in saved)  # every line whole
    assert f"{len(saved)} of {EPISODES} episodes saved" in ours[0]
    resume = ours[0].split("resume with: ", 1)[1]
    assert resume.endswith("--resume")
    args = shlex.split(resume)
    assert args[0] == "gaitgraph" and args[-1] == "--resume"
    # the printed command as printed; the process run resumes serially (a later
    # --executor wins), which also shows the results do not depend on the executor
    extra = ["--executor", "serial"] if executor != "serial" else []
    code, _, err = cli_main(*args[1:], *extra)
    assert code == 0, err
    _assert_same_as_reference(out, reference)


def test_a_torn_last_line_is_dropped_on_resume_and_by_report(cli_main, protocol, tmp_path):
    config, path_file, reference = protocol
    out = tmp_path / "torn"
    shutil.copytree(reference, out)
    lines = (out / "episodes.jsonl").read_text().splitlines(keepends=True)
    torn = "".join(lines[:5]) + lines[5][: len(lines[5]) // 2]  # a write cut mid-line
    (out / "episodes.jsonl").write_text(torn)
    for name in ("table1.md", "table1.csv", "cells.json"):
        (out / name).unlink()
    code, stdout, err = cli_main("report", str(out), "--json")
    assert code == 0, err
    assert "torn" in err
    assert sum(c["episodes"] for c in json.loads(stdout)["cells"]) == 5
    assert (out / "table1.md").is_file() and (out / "paths_nonflat.png").is_file()
    code, _, err = _evaluate(cli_main, config, path_file, out, "--resume")
    assert code == 0, err
    _assert_same_as_reference(out, reference)


def test_report_rebuilds_the_tables_of_a_finished_run(cli_main, protocol, tmp_path):
    _, _, reference = protocol
    out = tmp_path / "copy"
    shutil.copytree(reference, out)
    for name in ("table1.md", "table1.csv", "cells.json", "paths_flat.png"):
        (out / name).unlink()
    code, _, err = cli_main("report", str(out))
    assert code == 0, err
    for name in ("table1.md", "table1.csv"):
        assert (out / name).read_text() == (reference / name).read_text()
    assert (out / "paths_flat.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "extra, setting",
    [(["--option", "proposed.top_k=2"], "controller.proposed.top_k"),
     (["--backend", "exact"], "controller.proposed.backend")],
    ids=["controller-option", "backend"],
)  # fmt: skip
def test_resume_refuses_a_folder_written_with_other_settings(
    cli_main, protocol, tmp_path, extra, setting
):
    config, path_file, reference = protocol
    out = tmp_path / "other"
    shutil.copytree(reference, out)
    before = (out / "episodes.jsonl").read_bytes()
    code, _, err = _evaluate(cli_main, config, path_file, out, "--resume", *extra)
    assert code == 2
    assert setting in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert (out / "episodes.jsonl").read_bytes() == before


def test_resume_refuses_another_time_limit_and_a_fresh_run_refuses_a_used_folder(
    cli_main, protocol, tmp_path
):
    config, path_file, reference = protocol
    out = tmp_path / "used"
    shutil.copytree(reference, out)
    longer = tmp_path / "longer.toml"
    longer.write_text(config.read_text().replace("time_limit_s = 4.0", "time_limit_s = 5.0"))
    code, _, err = _evaluate(cli_main, longer, path_file, out, "--resume")
    assert code == 2 and "episode.time_limit_s" in err
    code, _, err = _evaluate(cli_main, config, path_file, out)
    assert code == 2 and "--resume" in err
    # a resume of a complete run runs nothing and rewrites the same tables
    (out / "table1.md").unlink()
    code, _, err = _evaluate(cli_main, config, path_file, out, "--resume")
    assert code == 0, err
    _assert_same_as_reference(out, reference)


@pytest.mark.slow
def test_ray_evaluation_interrupted_and_resumed(cli_main, protocol, tmp_path):
    """Ray starts a local cluster (about 15 s on the 2-core machine), hence slow."""
    pytest.importorskip("ray")
    config, path_file, reference = protocol
    out = tmp_path / "ray"
    command = _command(config, path_file, out, "--executor", "ray", "--workers", "1")
    process, stderr, exit_s = _interrupt(command, out, signal.SIGINT, after=2)
    assert process.returncode == 130, stderr
    assert exit_s < EXIT_GUARD_S
    code, _, err = _evaluate(cli_main, config, path_file, out, "--resume", "--executor", "serial")
    assert code == 0, err
    _assert_same_as_reference(out, reference)
