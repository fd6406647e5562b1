"""Suite-wide settings (docs/testing.md): Hypothesis profiles; one thread per OpenMP/BLAS
pool and Ray's workers at their starter's niceness in every test process; the longest
modules first; the ``cli_main`` and doc-block fixtures.

``ci`` (the default, used by ``make test``) is deterministic: examples are derived from
each test's own code (``derandomize``), nothing is read from or written to an example
database, and a failure prints the blob that reproduces it. ``fuzz`` (``make test-fuzz``)
draws fresh random examples, ten times as many, to explore. The profile is chosen by the
environment variable ``GAITGRAPH_HYPOTHESIS_PROFILE`` (``ci`` or ``fuzz``).

Property tests set ``max_examples`` only where a test must stay cheaper than the profile's
count; the profile's count is used otherwise, so ``fuzz`` scales them.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

import pytest
from hypothesis import settings

PROFILE_VARIABLE = "GAITGRAPH_HYPOTHESIS_PROFILE"

settings.register_profile(
    "ci",
    derandomize=True,
    database=None,
    deadline=None,  # shared 2-core machines: wall time says nothing about the code
    print_blob=True,
    max_examples=200,
)
settings.register_profile(
    "fuzz",
    derandomize=False,
    database=None,  # a failure prints its reproduction blob; nothing is stored
    deadline=None,
    print_blob=True,
    max_examples=2000,
)

#: One thread per OpenMP / BLAS pool in every test process and the processes it starts
#: (xdist workers, CLI subprocesses, pools): with ``make test``'s two workers on two cores,
#: a second thread per pool only competes with the other worker (and spins while it
#: waits); the networks and arrays under test are small (``training/rl.py`` measured the
#: same for its workers). Results do not depend on it: every comparison in the suite is
#: between runs made in this environment or against independent references.
for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
#: Ray's workers at the niceness of the process that starts them (Ray adds 15 by default:
#: a test's Ray workers then wait behind the other xdist worker, and on a machine whose
#: other jobs have priority they got ~1 % of a core; the Ray tests took 2.5-12 min).
os.environ.setdefault("RAY_worker_niceness", "0")

_profile = os.environ.get(PROFILE_VARIABLE, "ci")
if _profile not in ("ci", "fuzz"):
    raise ValueError(f"{PROFILE_VARIABLE} must be 'ci' or 'fuzz', got {_profile!r}")
settings.load_profile(_profile)


# -- helpers shared by several test modules (fixtures, so nothing imports conftest) ----


def _python_blocks(doc: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", doc.read_text(encoding="utf-8"), re.S | re.M)


@pytest.fixture(scope="session")
def run_doc_blocks():
    """``run(doc, min_blocks)``: a docs page's Python blocks, in order, in one namespace
    (returned); a failing block fails the test with its number."""

    def run(doc: Path, min_blocks: int = 1) -> dict:
        blocks = _python_blocks(doc)
        assert len(blocks) >= min_blocks
        namespace: dict = {"__name__": f"docs_{doc.stem}"}
        for i, block in enumerate(blocks):
            try:
                exec(compile(block, f"docs/{doc.name} python block {i + 1}", "exec"), namespace)
            except Exception as exc:  # re-raised with the block's number
                pytest.fail(f"docs/{doc.name} python block {i + 1} failed: {exc!r}")
        return namespace

    return run


def _children_left(timeout_s: float = 5.0) -> list:
    import multiprocessing
    import time

    # the pool's manager thread can reap a killed worker while active_children() polls
    # it (its waitpid then fails and the worker reads "alive"): allow that bookkeeping
    deadline = time.monotonic() + timeout_s
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    return multiprocessing.active_children()


@pytest.fixture(scope="session")
def children_left():
    """``children_left(timeout_s=5) -> list``: this process's child processes still alive
    after waiting up to ``timeout_s`` for their bookkeeping (workers a test stopped)."""
    return _children_left


def _run_main(*args: str) -> tuple[int, str, str]:
    from gaitgraph.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(list(args))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        else:
            code = 0
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="session")
def cli_main():
    """``cli_main(*args) -> (exit code, stdout, stderr)``: the console script's ``main`` run
    in this process (no seconds of importing torch per call, as a subprocess pays). One
    test per entry point keeps the installed script (``test_console_script_end_to_end``)
    and the interrupt tests keep real child processes."""
    return _run_main


#: The modules that took longest (docs/testing.md "Speed of the suite, second pass"), run
#: first. ``make test`` schedules whole modules (``--dist loadscope``: a module's fixtures
#: are made once, on one worker) in the collected order (``--no-loadscope-reorder``): a
#: long module collected last would keep one worker busy while the other idles.
LONGEST_FIRST = (
    "tests/training/test_rl.py",
    "tests/cli/test_evaluate_resume.py",
    "tests/cli/test_ray_cluster.py",
    "tests/sim/episodes/test_runner.py",
    "tests/cli/test_demo_cli.py",
    "tests/test_tutorial.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {module: i for i, module in enumerate(LONGEST_FIRST)}
    # stable: within a module, and among the modules not listed, the collected order
    items.sort(key=lambda item: rank.get(item.nodeid.split("::", 1)[0], len(rank)))
