from __future__ import annotations

import json

import pytest

_SPEC_KEYS = {
    "controller", "path", "terrain", "seed", "success", "failure_reason",
    "crosstrack_mean_m", "path_xy", "trajectory", "replans",
    "energy_J", "chassis_contact_fraction", "distance_m",
    "time_to_goal_s", "mean_speed_mps", "cost_of_transport",
}  # fmt: skip


class _Result:
    """A finished command as subprocess.run reports it (returncode, stdout, stderr)."""

    def __init__(self, code: int, out: str, err: str) -> None:
        self.returncode, self.stdout, self.stderr = code, out, err


def _gaitgraph(cli_main, *args: str) -> _Result:
    """The console script's main in this process (``cli_main``, tests/cli/conftest.py;
    serial executor, no workers): a second interpreter per command cost seconds of
    imports; test_pgm_cli.py's test_console_script_end_to_end runs the installed script."""
    return _Result(*cli_main(*args))


@pytest.fixture(scope="module")
def short_results(tmp_path_factory, cli_main):
    root = tmp_path_factory.mktemp("evaluate")
    config = root / "short.toml"
    config.write_text("[evaluate]\ntime_limit_s = 3.0\nexecutor = 'serial'\n")
    out = root / "res"
    r = _gaitgraph(
        cli_main,
        "evaluate", "--config", str(config), "--controllers", "baseline", "--paths", "1,2",
        "--terrains", "flat,nonflat", "--repeats", "1", "--seed", "5", "--out", str(out), "--json",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return out, json.loads(r.stdout)


def test_evaluate_writes_spec_episodes_jsonl(short_results):
    out, summary = short_results
    assert summary["out"] == str(out)
    assert [(c["path"], c["terrain"]) for c in summary["cells"]] == [
        ("1", "flat"), ("1", "nonflat"), ("2", "flat"), ("2", "nonflat"),
    ]  # fmt: skip
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 4
    for line in lines:
        record = json.loads(line)
        assert set(record) == _SPEC_KEYS
        assert record["failure_reason"] == "time_limit"
        assert len(record["trajectory"]) >= 30  # >= 10 Hz over 3 s
        assert all(len(row) == 4 for row in record["trajectory"])
        assert {"t", "E", "E_true", "B", "params", "T_P", "candidates", "survivors"} <= set(
            record["replans"][0]
        )
    for cell in summary["cells"]:
        assert cell["episodes"] == 1 and cell["success_rate"] == 0.0


def test_plot_paths_draws_the_results(short_results, tmp_path, cli_main):
    out, _ = short_results
    png = tmp_path / "p.png"
    r = _gaitgraph(
        cli_main, "plot", "paths", "--results", str(out), "--paths", "2", "--out", str(png)
    )
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_writes_a_gif(tmp_path, cli_main):
    gif = tmp_path / "walk.gif"
    r = _gaitgraph(
        cli_main,
        "render", "--controller", "baseline", "--paths", "1", "--terrain", "nonflat",
        "--time-limit", "1.0", "--out", str(gif), "--json",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert gif.read_bytes()[:3] == b"GIF"
    assert json.loads(r.stdout)["sim_s"] == pytest.approx(1.0)


def test_controller_options_from_the_command_line_and_the_config(tmp_path, cli_main):
    out = tmp_path / "res"
    config = tmp_path / "opts.toml"
    config.write_text("[evaluate]\ntime_limit_s = 2.0\nexecutor = 'serial'\n")
    r = _gaitgraph(
        cli_main,
        "evaluate", "--config", str(config), "--controllers", "proposed", "--paths", "1",
        "--terrains", "flat", "--option", "proposed.top_k=2", "--out", str(out), "--json",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["cells"][0]["episodes"] == 1
    config.write_text(
        "[evaluate]\ntime_limit_s = 2.0\nexecutor = 'serial'\n"
        "[evaluate.controller_options.proposed]\ntop_k = 'many'\n"
    )
    r = _gaitgraph(cli_main, "evaluate", "--config", str(config), "--controllers", "proposed",
                   "--paths", "1", "--terrains", "flat", "--out", str(out))  # fmt: skip
    assert r.returncode == 2 and "top_k" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "args, word",
    [
        (["evaluate", "--path-file", "{one}", "--terrains", "flat"], "2 points"),
        (["evaluate", "--controllers", "pid"], "pid"),
        (["evaluate", "--paths", "7"], "--paths"),
        (["evaluate", "--terrains", "mud"], "--terrains"),
        (["evaluate", "--repeats", "0"], "--repeats"),
        (["evaluate", "--ray-address", "auto"], "--executor ray"),
        (["render", "--out", "walk.png"], "--out"),
        (["evaluate", "--controllers", "proposed", "--option", "top_k=8"], "CONTROLLER.KEY"),
        (["evaluate", "--controllers", "proposed", "--option", "proposed.beam=8"], "beam"),
        (["evaluate", "--controllers", "proposed", "--option", "proposed.top_k=0"], "top_k"),
        (["evaluate", "--controllers", "baseline", "--option", "kent2021.top_k=2"], "kent2021"),
    ],
    ids=[
        "one-point-path",
        "controller",
        "path",
        "terrain",
        "repeats",
        "ray-address",
        "render-out",
        "option-form",
        "option-unknown",
        "option-value",
        "option-controller",
    ],
)
def test_bad_inputs_exit_2_with_one_line(tmp_path, args, word, cli_main):
    # in this process (the console script's main): a second interpreter per case cost
    # 8-35 s of imports under load; test_console_script_end_to_end runs the real script
    one = tmp_path / "one.csv"
    one.write_text("x,y\n0,0\n")
    args = [a.replace("{one}", str(one)) for a in args]
    if args[0] == "evaluate":
        args = [*args, "--out", str(tmp_path / "o")]
    code, _, err = cli_main(*args)
    assert code == 2, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    assert word in err
