"""``--ray-address`` on a real cluster started as a user starts one (issue 20 §4): a head
and a second node by ``ray start`` (1 CPU each, token authentication, docs/evaluation.md),
then ``gaitgraph evaluate`` and ``gaitgraph train ga`` through the address, compared with
the serial runs; and the one-line error for a process without the cluster's token.

The cluster is this module's alone: its own temp dir, free ports, its own token file
(never ~/.ray/auth_token), node IP 127.0.0.2 (loopback; Ray 2.60 rewrites 127.0.0.1 to
the machine's address, docs/evaluation.md). It is stopped by killing the process groups
its ``ray start`` commands made and any process naming its temp dir, never ``ray stop``
(which stops every cluster on the machine). Select with ``-m ray_cluster``.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ray_cluster

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
NODE_IP = "127.0.0.2"
#: Ray's message when a node's raylet did not register within its fixed 30 s
RAY_START_TIMEOUT = "The current node timed out during startup"
#: seconds a driver tries to reach the GCS before giving up (Ray's default is 20)
FAIL_FAST = {"RAY_gcs_server_port_wait_time_s": "2"}


def _free_ports(count: int) -> list[int]:
    sockets = [socket.socket() for _ in range(count)]
    try:
        for s in sockets:
            s.bind(("", 0))
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


def _running(pid: int) -> bool:
    """Whether ``pid`` exists and is not a zombie (a killed child not yet reaped)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def _processes_naming(text: str) -> list[int]:
    """PIDs of processes whose command line contains ``text`` (this module's temp dir)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text.encode() in (entry / "cmdline").read_bytes():
                    pids.append(int(entry.name))
            except OSError:
                continue
    return pids


def _stop(groups: list[int], temp_dir: str) -> list[int]:
    """Stop what this module started: its process groups, then any process naming its
    temp dir; SIGTERM, then SIGKILL after 2 s. Returns the PIDs still alive."""

    def alive() -> list[int]:
        pids = set(_processes_naming(temp_dir))
        for pgid in groups:
            try:
                os.killpg(pgid, 0)
            except ProcessLookupError:
                continue
            for entry in Path("/proc").iterdir():
                if entry.name.isdigit():
                    try:
                        if os.getpgid(int(entry.name)) == pgid:
                            pids.add(int(entry.name))
                    except OSError:
                        continue
        return sorted(pid for pid in pids if _running(pid))

    for signum, grace_s in ((signal.SIGTERM, 2.0), (signal.SIGKILL, 5.0)):
        for pid in alive():
            try:
                os.kill(pid, signum)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace_s
        while alive() and time.monotonic() < deadline:
            time.sleep(0.1)
    return alive()


@contextlib.contextmanager
def two_node_cluster():
    """(address, env with the cluster's token, temp dir) of a two-node cluster, stopped
    on leaving."""
    pytest.importorskip("ray")
    try:
        with socket.socket() as s:
            s.bind((NODE_IP, 0))
    except OSError:
        pytest.skip(f"{NODE_IP} is not a loopback address here")
    temp_dir = tempfile.mkdtemp(prefix="gg-ray-")  # short: ray's socket paths must be
    token = Path(temp_dir) / "token"
    token.write_text(secrets.token_hex(32))
    env = {k: v for k, v in os.environ.items() if not k.startswith(("RAY_", "GAITGRAPH_"))}
    # workers at the niceness of `ray start` (Ray adds 15: tests/conftest.py)
    env.update(RAY_AUTH_MODE="token", RAY_AUTH_TOKEN_PATH=str(token), RAY_worker_niceness="0")
    port, client, dash, agent_head, agent_node = _free_ports(5)
    common = [str(BIN / "ray"), "start", f"--node-ip-address={NODE_IP}", "--num-cpus=1",
              f"--temp-dir={temp_dir}", "--disable-usage-stats",
              "--object-store-memory=100000000", "--include-log-monitor=false"]  # fmt: skip
    commands = [
        [*common, "--head", f"--port={port}", "--include-dashboard=false",
         f"--ray-client-server-port={client}", f"--dashboard-port={dash}",
         f"--dashboard-agent-listen-port={agent_head}"],
        [*common, f"--address={NODE_IP}:{port}", f"--dashboard-agent-listen-port={agent_node}"],
    ]  # fmt: skip
    starts: list[subprocess.Popen] = []
    try:
        for i, command in enumerate(commands):
            log = Path(temp_dir) / f"ray_start_{i}.log"  # a file: the daemons outlive it
            with open(log, "w") as fh:
                # its own session: every daemon it leaves behind is in this process group
                starts.append(subprocess.Popen(command, env=env, stdout=fh, stderr=fh,
                                               start_new_session=True))  # fmt: skip
            # a hang guard: a start takes 8-25 s here, minutes when the 2 cores are crowded
            code = starts[-1].wait(timeout=300)
            if code != 0 and RAY_START_TIMEOUT in log.read_text():
                # Ray's own fixed 30 s for a raylet to register (ray._private.node): on a
                # crowded machine (load average > 12 on the 2 cores) it can run out
                pytest.skip(f"ray start: {RAY_START_TIMEOUT} (the machine is overloaded)")
            assert code == 0, log.read_text()[-3000:]
        yield f"{NODE_IP}:{port}", env, temp_dir
    finally:
        left = _stop([p.pid for p in starts], temp_dir)
        for start in starts:  # reap them (a killed child stays a zombie until waited for)
            if start.poll() is None:
                start.kill()
            start.wait()
        shutil.rmtree(temp_dir, ignore_errors=True)
        assert not left, f"processes of the test cluster still alive: {left}"


#: a hang guard for each command, not a budget: on the crowded 2-core machine (load
#: average 12) the 4-episode evaluation through the cluster alone has taken 83 s; this
#: whole test 43 s at load average 8
HANG_GUARD_S = 600


def _gaitgraph(args: list[str], env: dict, timeout: float = HANG_GUARD_S):
    return subprocess.run(
        [str(BIN / "gaitgraph"), *args], env=env, capture_output=True, text=True,
        timeout=timeout, cwd=ROOT,
    )  # fmt: skip


def _lines(folder: Path) -> list[str]:
    return sorted((folder / "episodes.jsonl").read_text().splitlines())


def _check_two_nodes(address: str, env: dict) -> None:
    script = (
        f"import ray; ray.init(address={address!r}, log_to_driver=False); "
        "print(sum(n['Alive'] for n in ray.nodes()), ray.cluster_resources()['CPU'])"
    )
    r = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                       timeout=HANG_GUARD_S)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[-2:] == ["2", "2.0"]


def _check_runs_equal_the_serial_runs(address: str, env: dict, tmp_path: Path, cli_main):
    path = tmp_path / "short.csv"
    path.write_text("x,y\n0,0\n0.5,0.02\n1.0,0.08\n1.5,0.18\n")
    # the quick protocol (configs/quick.toml), cut to 4 short episodes
    evaluate = ["evaluate", "--config", str(ROOT / "configs" / "quick.toml"),
                "--controllers", "baseline,proposed", "--path-file", str(path),
                "--terrains", "flat,boards@0.05", "--repeats", "1", "--json"]  # fmt: skip
    ga = ["train", "ga", "--cpg", "proposed", "--population", "2", "--generations", "1",
          "--rollout-s", "1.0", "--rows-per-combination", "2", "--environments", "0,0.05",
          "--behaviours", "0.4", "--no-progress", "--json"]  # fmt: skip
    outputs = {}
    for name in ("serial", "cluster"):
        extra = ["--executor", "serial"]
        if name == "cluster":
            extra = ["--executor", "ray", "--ray-address", address]
        csv = tmp_path / f"mapping_{name}.csv"
        runs = ([*evaluate, *extra, "--out", str(tmp_path / f"eval_{name}")],
                [*ga, *extra, "--out", str(csv)])  # fmt: skip
        results = []
        for args in runs:
            if name == "serial":  # in this process: no seconds of importing torch
                code, stdout, stderr = cli_main(*args)
            else:  # the driver in its own process, with the cluster's token in its env
                r = _gaitgraph(args, env)
                code, stdout, stderr = r.returncode, r.stdout, r.stderr
            assert code == 0, stderr[-3000:]
            results.append(json.loads(stdout))
        outputs[name] = (*results, csv.read_text())
    assert _lines(tmp_path / "eval_cluster") == _lines(tmp_path / "eval_serial")
    assert len(_lines(tmp_path / "eval_serial")) == 4
    assert outputs["cluster"][0]["cells"] == outputs["serial"][0]["cells"]
    assert outputs["cluster"][1]["rollouts"] == outputs["serial"][1]["rollouts"] == 4
    assert outputs["cluster"][2] == outputs["serial"][2]  # the same mapping, row for row
    provenance = json.loads((tmp_path / "mapping_cluster.provenance.json").read_text())
    assert provenance["executor"] == "ray"


def _check_refused(address: str, env: dict, tmp_path: Path, mode: str) -> None:
    env = {k: v for k, v in env.items() if not k.startswith("RAY_AUTH")} | FAIL_FAST
    if mode == "another-token":
        other = tmp_path / "other_token"
        other.write_text(secrets.token_hex(32))
        env |= {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN_PATH": str(other)}
        todo = ["refused this process's token", "RAY_AUTH_TOKEN_PATH", "ray get-auth-token"]
    else:  # the case: RAY_AUTH_MODE not set (and no ~/.ray/auth_token to fall back on)
        env |= {"HOME": str(tmp_path)}
        todo = ["token authentication", "RAY_AUTH_MODE=token", "ray get-auth-token"]
    out = tmp_path / f"refused_{mode}"
    r = _gaitgraph(["evaluate", "--controllers", "baseline", "--paths", "1", "--terrains",
                    "flat", "--executor", "ray", "--ray-address", address, "--out", str(out)],
                   env, timeout=HANG_GUARD_S)  # fmt: skip
    assert r.returncode == 2, r.stderr[-3000:]
    ours = [line for line in r.stderr.splitlines() if line.startswith("gaitgraph:")]
    assert len(ours) == 1 and "Traceback" not in r.stderr
    assert f"ray address {address}: cannot connect" in ours[0]
    assert all(words in ours[0] for words in todo), ours[0]
    assert "docs/evaluation.md" in ours[0]
    assert not out.exists()  # nothing written: the same command works once fixed


def test_a_cluster_started_by_ray_start_runs_evaluate_and_the_ga_as_serial_runs_do(
    tmp_path, cli_main
):
    """One test, one cluster: pytest-xdist would start a cluster per worker for a
    module-scoped fixture shared by several tests."""
    with two_node_cluster() as (address, env, _temp_dir):
        _check_two_nodes(address, env)
        _check_runs_equal_the_serial_runs(address, env, tmp_path, cli_main)
        for mode in ("unset", "another-token"):
            _check_refused(address, env, tmp_path, mode)
