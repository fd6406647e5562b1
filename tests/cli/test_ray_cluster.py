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
        return sorted(pids)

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


@pytest.fixture(scope="module")
def cluster():
    """(address, env with the cluster's token, temp dir) of a two-node cluster."""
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
    env.update(RAY_AUTH_MODE="token", RAY_AUTH_TOKEN_PATH=str(token))
    port, client, dash, agent_head, agent_node = _free_ports(5)
    common = [str(BIN / "ray"), "start", f"--node-ip-address={NODE_IP}", "--num-cpus=1",
              f"--temp-dir={temp_dir}", "--disable-usage-stats",
              "--object-store-memory=100000000"]  # fmt: skip
    commands = [
        [*common, "--head", f"--port={port}", "--include-dashboard=false",
         f"--ray-client-server-port={client}", f"--dashboard-port={dash}",
         f"--dashboard-agent-listen-port={agent_head}"],
        [*common, f"--address={NODE_IP}:{port}", f"--dashboard-agent-listen-port={agent_node}"],
    ]  # fmt: skip
    groups: list[int] = []
    try:
        for command in commands:
            # its own session: every daemon it leaves behind is in this process group
            started = subprocess.Popen(
                command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                start_new_session=True,
            )  # fmt: skip
            groups.append(started.pid)
            stdout, stderr = started.communicate(timeout=120)
            assert started.returncode == 0, stdout[-2000:] + stderr[-2000:]
        yield f"{NODE_IP}:{port}", env, temp_dir
    finally:
        left = _stop(groups, temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)
        assert not left, f"processes of the test cluster still alive: {left}"


def _gaitgraph(args: list[str], env: dict, timeout: float = 180):
    return subprocess.run(
        [str(BIN / "gaitgraph"), *args], env=env, capture_output=True, text=True,
        timeout=timeout, cwd=ROOT,
    )  # fmt: skip


def _lines(folder: Path) -> list[str]:
    return sorted((folder / "episodes.jsonl").read_text().splitlines())


def test_two_nodes_joined(cluster):
    address, env, _ = cluster
    script = (
        f"import ray; ray.init(address={address!r}, log_to_driver=False); "
        "print(sum(n['Alive'] for n in ray.nodes()), ray.cluster_resources()['CPU'])"
    )
    r = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[-2:] == ["2", "2.0"]


def test_evaluate_and_a_ga_generation_through_the_address_equal_the_serial_runs(
    cluster, tmp_path, cli_main
):
    address, env, _ = cluster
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


@pytest.mark.parametrize("mode", ["unset", "another-token"])
def test_a_process_without_the_clusters_token_gets_one_line_saying_what_to_do(
    cluster, tmp_path, mode
):
    address, env, _ = cluster
    env = {k: v for k, v in env.items() if not k.startswith("RAY_AUTH")} | FAIL_FAST
    if mode == "another-token":
        other = tmp_path / "other_token"
        other.write_text(secrets.token_hex(32))
        env |= {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN_PATH": str(other)}
        todo = ["refused this process's token", "RAY_AUTH_TOKEN_PATH", "ray get-auth-token"]
    else:  # the case: RAY_AUTH_MODE not set (and no ~/.ray/auth_token to fall back on)
        env |= {"HOME": str(tmp_path)}
        todo = ["token authentication", "RAY_AUTH_MODE=token", "ray get-auth-token"]
    out = tmp_path / "refused"
    r = _gaitgraph(["evaluate", "--controllers", "baseline", "--paths", "1", "--terrains",
                    "flat", "--executor", "ray", "--ray-address", address, "--out", str(out)],
                   env, timeout=120)  # fmt: skip
    assert r.returncode == 2, r.stderr[-3000:]
    ours = [line for line in r.stderr.splitlines() if line.startswith("gaitgraph:")]
    assert len(ours) == 1 and "Traceback" not in r.stderr
    assert f"ray address {address}: cannot connect" in ours[0]
    assert all(words in ours[0] for words in todo), ours[0]
    assert "docs/evaluation.md" in ours[0]
    assert not out.exists()  # nothing written: the same command works once fixed
