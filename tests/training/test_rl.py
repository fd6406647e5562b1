"""PPO on the graph policy: the update's direction, GAE's cuts, resume, config errors."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium import spaces

from cpg import DEFAULT_DOMAINS, PARAM_NAMES
from pgm import FactorGraph, NeuralFactor, Variable
from training.policy import GraphPolicy
from training.ppo import Batch, PPOConfig, ValueNetwork, advantages, make_optimizer, ppo_update
from training.rl import RLConfig, episode_seeds, train_rl

FIXED = {"d": 2.0, "k2": np.pi, "k3": 0.0, "k4": np.pi, "k5": 0.0, "k6": np.pi, "b": 0.1, "h": 0.2}


def _step_length_graph(seed: int = 0) -> FactorGraph:
    """a1 | B and a2 | a1, B: the behaviour half of fig5 (softmax regressions)."""
    variables = [Variable(n, list(DEFAULT_DOMAINS[n])) for n in ("a1", "a2")]
    factors = [
        NeuralFactor("a1", ["a1"], context=["B"], seed=seed),
        NeuralFactor("a2", ["a2", "a1"], context=["B"], hidden=[4], seed=seed + 1),
    ]
    return FactorGraph(variables, factors, contexts=["B"])


class StepLengthEnv(gymnasium.Env):
    """A stand-in with PathFollowingEnv's spaces (SPEC §6.10) for the learner's own tests:
    4 decisions; reward 1 − 20·|(a2 − a1) − 0.1·B| per decision (turn by the step
    difference); B drawn per decision from the reset seed; success if every reward > 0.5."""

    def __init__(self, steps: int = 4, footprint_m: tuple = (0.1, 0.2)) -> None:
        # footprint_m: unused; a tuple-valued keyword, as TerrainConfig fields are
        sizes = [len(DEFAULT_DOMAINS[n]) for n in PARAM_NAMES]
        self.action_space = spaces.MultiDiscrete(sizes)
        self.observation_space = spaces.Dict(
            {
                "E": spaces.Box(0.0, 1.0, (1,), np.float32),
                "B": spaces.Box(-20.0, 20.0, (1,), np.float32),
                "progress": spaces.Box(0.0, 1.0, (1,), np.float32),
                "params": spaces.MultiDiscrete(sizes),
            }
        )
        self.steps = steps

    def _obs(self):
        return {
            "E": np.array([0.0], np.float32),
            "B": np.array([self.b[self.t]], np.float32),
            "progress": np.array([self.t / self.steps], np.float32),
            "params": np.zeros(10, np.int64),
        }

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.b = self.np_random.uniform(-1.0, 1.0, self.steps + 1)
        self.t, self.good = 0, True
        return self._obs(), {}

    def step(self, action):
        a1 = DEFAULT_DOMAINS["a1"][int(action[6])]
        a2 = DEFAULT_DOMAINS["a2"][int(action[7])]
        reward = 1.0 - 20.0 * abs((a2 - a1) - 0.1 * self.b[self.t])
        self.good &= reward > 0.5
        self.t += 1
        done = self.t >= self.steps
        info = {"failure_reason": None if self.good else "bad_turns"} if done else {}
        return self._obs(), float(reward), done and self.good, done and not self.good, info


ENV_ID = "gaitgraph-test/StepLength-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point=StepLengthEnv)


def _tiny(**ppo) -> RLConfig:
    settings = dict(updates=3, episodes_per_update=3, epochs=2, minibatch_size=5, seed=7,
                    learning_rate=3e-3)  # fmt: skip
    settings.update(ppo)
    return RLConfig(env_id=ENV_ID, variants=({"footprint_m": (0.1, 0.2)},), fixed=FIXED,
                    executor="serial",
                    ppo=PPOConfig(**settings))  # fmt: skip


def _synthetic_batch(policy: GraphPolicy, good: np.ndarray, bad: np.ndarray) -> Batch:
    """8 one-decision episodes at B = 0.5: four drew ``good`` (reward +1), four ``bad``
    (reward −1)."""
    indices = np.stack([good] * 4 + [bad] * 4)
    ctx = torch.full((8,), 0.5)
    with torch.no_grad():
        logp = policy.distribution({"B": ctx}).log_prob(torch.as_tensor(indices))
    ones = np.ones(8, dtype=bool)
    return Batch(
        features=torch.zeros(8, 3),
        next_features=torch.zeros(8, 3),
        contexts=ctx[:, None],
        indices=torch.as_tensor(indices),
        log_prob=logp.detach(),
        rewards=torch.tensor([1.0] * 4 + [-1.0] * 4),
        done=torch.as_tensor(ones),
        terminated=torch.as_tensor(ones),
    )


def test_one_update_moves_pi_towards_the_positive_advantage():
    policy = GraphPolicy(_step_length_graph(), ("B",), fixed=FIXED)
    value = ValueNetwork(3, (8,), seed=0)
    config = PPOConfig(epochs=1, minibatch_size=8, learning_rate=0.01, entropy_coef=0.0)
    optimizer = make_optimizer(policy, value, config)
    good, bad = np.array([0, 4]), np.array([4, 0])  # (a1, a2) indices: turn left / right
    batch = _synthetic_batch(policy, good, bad)
    before = [p.detach().clone() for p in policy.networks.parameters()]
    stats = ppo_update(policy, value, optimizer, batch, config, update=0)
    after = list(policy.networks.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(before, after))
    with torch.no_grad():
        new = policy.distribution({"B": torch.full((8,), 0.5)}).log_prob(batch.indices)
    assert torch.all(new[:4] > batch.log_prob[:4])  # the good draw became more likely
    assert torch.all(new[4:] < batch.log_prob[4:])  # the bad one less
    assert stats["clip_fraction"] == 0.0 and np.isfinite(stats["policy_loss"])


def test_advantages_are_cut_at_episode_ends():
    value = ValueNetwork(1, (4,), seed=1)
    with torch.no_grad():
        for p in value.parameters():
            p.zero_()  # V = 0: advantages are discounted reward sums
    batch = Batch(
        features=torch.zeros(4, 1), next_features=torch.zeros(4, 1),
        contexts=torch.zeros(4, 1), indices=torch.zeros(4, 1, dtype=torch.long),
        log_prob=torch.zeros(4, dtype=torch.float64), rewards=torch.tensor([1.0, 2.0, 4.0, 8.0]),
        done=torch.tensor([False, True, False, True]),
        terminated=torch.tensor([False, True, False, True]),
    )  # fmt: skip
    adv, target = advantages(batch, value, gamma=0.5, lmbda=1.0)
    torch.testing.assert_close(adv, torch.tensor([1.0 + 0.5 * 2.0, 2.0, 4.0 + 0.5 * 8.0, 8.0]))
    torch.testing.assert_close(target, adv)


def test_gae_bootstraps_a_truncated_episode_from_its_last_value():
    # V(f) = 2 f + 0.5 (a linear value network), gamma = 0.5, lambda = 0.8; episode A
    # (3 decisions) is truncated by the time limit, episode B (2 decisions) terminates
    value = ValueNetwork(1, (), seed=1)
    with torch.no_grad():
        value.mlp[0].weight.fill_(2.0)
        value.mlp[0].bias.fill_(0.5)
    batch = Batch(
        features=torch.tensor([[0.0], [1.0], [2.0], [0.5], [1.5]]),
        next_features=torch.tensor([[1.0], [2.0], [3.0], [1.5], [2.5]]),
        contexts=torch.zeros(5, 1), indices=torch.zeros(5, 1, dtype=torch.long),
        log_prob=torch.zeros(5, dtype=torch.float64),
        rewards=torch.tensor([1.0, 2.0, 4.0, 8.0, 16.0]),
        done=torch.tensor([False, False, True, False, True]),
        terminated=torch.tensor([False, False, False, False, True]),
    )  # fmt: skip
    adv, target = advantages(batch, value, gamma=0.5, lmbda=0.8)
    # by hand: V = 0.5, 2.5, 4.5, 1.5, 3.5; V(next) = 2.5, 4.5, 6.5, 3.5, 5.5
    # delta = r + gamma V(next) [not after a termination] - V:
    #   1.75, 1.75, 2.75 (the truncated end: 4 + 0.5 * 6.5 - 4.5), 8.25, 12.5 (16 - 3.5)
    # A_t = delta_t + gamma lambda A_{t+1} within an episode (gamma lambda = 0.4):
    #   A2 = 2.75, A1 = 1.75 + 0.4 * 2.75 = 2.85, A0 = 1.75 + 0.4 * 2.85 = 2.89;
    #   A4 = 12.5, A3 = 8.25 + 0.4 * 12.5 = 13.25
    torch.testing.assert_close(adv, torch.tensor([2.89, 2.85, 2.75, 13.25, 12.5]))
    torch.testing.assert_close(target, torch.tensor([3.39, 5.35, 7.25, 14.75, 16.0]))


def _clip_batch(policy: GraphPolicy, shifts: np.ndarray) -> Batch:
    """_synthetic_batch with log π_old = log π − ``shifts``: the ratios are exp(shifts)."""
    batch = _synthetic_batch(policy, np.array([0, 4]), np.array([4, 0]))
    return Batch(**{**batch.__dict__, "log_prob": batch.log_prob - torch.as_tensor(shifts)})


def test_the_ppo_loss_and_clip_fraction_equal_a_hand_computation():
    policy = GraphPolicy(_step_length_graph(), ("B",), fixed=FIXED)
    value = ValueNetwork(3, (8,), seed=0)
    with torch.no_grad():
        for p in value.parameters():
            p.zero_()  # V = 0: one-decision episodes' advantages are their rewards
    config = PPOConfig(epochs=1, minibatch_size=8, learning_rate=0.01, entropy_coef=0.0)
    optimizer = make_optimizer(policy, value, config)
    # rewards +1 (4 draws), -1 (4 draws); ratios exp(shift): 1.65 and 0.61 are outside
    # [1 - 0.2, 1 + 0.2] (clipped), 1.105 and 0.905 inside
    shifts = np.array([0.5, 0.1, -0.5, -0.1, 0.5, 0.1, -0.5, -0.1])
    batch = _clip_batch(policy, shifts)
    stats = ppo_update(policy, value, optimizer, batch, config, update=0)
    ratio = np.exp(shifts)
    adv = np.array([1.0] * 4 + [-1.0] * 4) / np.sqrt(8 / 7)  # standardised (n - 1 std)
    surrogate = np.minimum(ratio * adv, np.clip(ratio, 0.8, 1.2) * adv)
    assert stats["policy_loss"] == pytest.approx(-surrogate.mean(), rel=1e-6)
    assert stats["clip_fraction"] == 0.5  # |r - 1| > 0.2 for the shifts of ±0.5
    assert stats["approx_kl"] == pytest.approx(np.mean((ratio - 1) - shifts), rel=1e-6)
    assert stats["value_loss"] == pytest.approx(1.0)  # (V - target)² = r² = 1


def test_a_clipped_ratio_gives_the_policy_no_gradient():
    # every ratio beyond the clip on the side its advantage pushes towards (A > 0 with
    # r > 1.2, A < 0 with r < 0.8): the clipped surrogate is constant, so the factor
    # networks keep their weights (Adam's step of a zero gradient is zero); inside the clip
    # (ratios 1.105 / 0.905) the same step moves them
    for shift, moves in ((0.5, False), (0.1, True)):
        policy = GraphPolicy(_step_length_graph(), ("B",), fixed=FIXED)
        value = ValueNetwork(3, (8,), seed=0)
        config = PPOConfig(epochs=1, minibatch_size=8, learning_rate=0.01, entropy_coef=0.0)
        optimizer = make_optimizer(policy, value, config)
        batch = _clip_batch(policy, np.array([shift] * 4 + [-shift] * 4))
        before = [p.detach().clone() for p in policy.networks.parameters()]
        stats = ppo_update(policy, value, optimizer, batch, config, update=0)
        same = [torch.equal(a, b) for a, b in zip(before, policy.networks.parameters())]
        assert all(same) is not moves, (shift, same)
        assert stats["clip_fraction"] == (0.0 if moves else 1.0)


def test_training_seeds_are_disjoint_from_evaluation_seeds():
    config = _tiny()
    seeds = [s for u in range(5) for s, _, _ in episode_seeds(config, u)]
    assert min(seeds) >= 2**32  # evaluation seeds are 32-bit (SeedSequence.generate_state)
    assert len(set(seeds)) == len(seeds)


def test_ppo_learns_the_stand_in_turning_task(tmp_path):
    config = _tiny(updates=12, episodes_per_update=8, epochs=4, minibatch_size=16)
    summary = train_rl(config, tmp_path, graph=_step_length_graph())
    rows = (tmp_path / "log.csv").read_text().splitlines()
    assert len(rows) == 13 and rows[0].startswith("update,episodes,decisions,mean_return")
    returns = [float(r.split(",")[3]) for r in rows[1:]]
    assert np.mean(returns[-3:]) > np.mean(returns[:3]) + 0.5
    assert (tmp_path / "learning_curve.png").stat().st_size > 1000
    assert summary["updates"] == 12


def _weights(directory):
    from safetensors.torch import load

    return load((directory / "checkpoint.safetensors").read_bytes())


def _log_rows(directory) -> list[dict]:
    """log.csv's rows without the wall time (the only column a rerun may change)."""
    import csv

    with open(directory / "log.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


def test_resume_equals_uninterrupted(tmp_path):
    whole, part = tmp_path / "whole", tmp_path / "part"
    train_rl(_tiny(updates=3), whole, graph=_step_length_graph())
    train_rl(_tiny(updates=1), part, graph=_step_length_graph())
    with pytest.raises(ValueError, match="already holds a run"):
        train_rl(_tiny(updates=3), part, graph=_step_length_graph())
    # a fresh graph object: everything comes back from the checkpoint
    train_rl(_tiny(updates=3), part, resume=True, graph=_step_length_graph(seed=99))
    a, b = _weights(whole), _weights(part)
    assert sorted(a) == sorted(b) and any(k.startswith("adam/") for k in a)
    for key in a:
        assert torch.equal(a[key], b[key]), key
    # every row, the two the resumed run wrote included; only the wall time differs
    rows_whole, rows_part = _log_rows(whole), _log_rows(part)
    assert [r["update"] for r in rows_part] == ["1", "2", "3"]
    assert rows_part == rows_whole
    with pytest.raises(ValueError, match="other settings.*ppo"):
        train_rl(_tiny(updates=4, clip=0.3), part, resume=True, graph=_step_length_graph())


def test_the_result_is_an_ordinary_spec_with_safetensors(tmp_path):
    from pgm.spec import load_graph

    train_rl(_tiny(updates=1), tmp_path, graph=_step_length_graph())
    spec = json.loads((tmp_path / "policy.json").read_text())
    assert spec["weights"] == "policy.safetensors"
    loaded = load_graph(tmp_path / "policy.json")
    ckpt = _weights(tmp_path)
    for f in loaded.neural_factors():
        for key, t in f.network.state_dict().items():
            assert torch.equal(t, ckpt[f"policy/{f.name}/{key}"])


def test_the_policy_clips_to_the_graphs_trained_range_in_workers_and_says_so(tmp_path):
    from dataclasses import replace

    from pgm.spec import graph_to_spec, save_graph
    from sim.control.inference_controllers import trained_context_range
    from training.rl import PolicyEpisodes

    spec = tmp_path / "graph" / "steps.json"
    spec.parent.mkdir()
    save_graph(_step_length_graph(), spec)
    (spec.parent / "steps.fit.json").write_text(json.dumps({"context_range": {"B": [0, 0.5]}}))
    out = tmp_path / "run"
    config = replace(_tiny(updates=1), graph=str(spec))
    train_rl(config, out, graph=_step_length_graph())
    assert trained_context_range(out / "policy.json") == {"E": (0.0, 0.1), "B": (0.0, 0.5)}
    # a worker's unit of work clips as the policy does: |B| of U(-1, 1) draws, at most 0.5
    policy = GraphPolicy(_step_length_graph(), ("B",), fixed=FIXED)
    task = PolicyEpisodes(
        json.dumps(graph_to_spec(policy.graph)), policy.weights_bytes(), ENV_ID,
        config.variants, config.fixed, ((1, 2, 0), (3, 4, 0)), None, (("B", (0.0, 0.5)),),
    )  # fmt: skip
    contexts = np.concatenate([e["contexts"] for e in task.run()])
    assert contexts.max() == 0.5 and contexts.min() >= 0.0
    unclipped = replace(task, context_range=())
    assert np.concatenate([e["contexts"] for e in unclipped.run()]).max() > 0.5


def test_config_errors_are_named():
    with pytest.raises(ValueError, match="rl.ppo: unknown key 'lr'"):
        RLConfig.from_dict({"ppo": {"lr": 0.1}})
    with pytest.raises(ValueError, match="rl: unknown key 'grpah'"):
        RLConfig.from_dict({"grpah": "fig5"})
    with pytest.raises(ValueError, match="ppo.clip: expected a number > 0"):
        PPOConfig(clip=0)
    with pytest.raises(ValueError, match="init: expected 'shipped' or 'random'"):
        RLConfig(init="trained")
    with pytest.raises(ValueError, match="executor"):
        RLConfig(executor="slurm")
    config = RLConfig.from_dict(
        {"graph": "kent2021", "env": {"variants": [{"path": 2, "terrain": "flat"}]},
         "ppo": {"updates": 2, "value_hidden": [8]}}
    )  # fmt: skip
    assert config.variants == ((("path", 2), ("terrain", "flat")),)
    assert config.ppo.value_hidden == (8,) and config.graph == "kent2021"


def _cli(capsys, *args: str) -> tuple[int, str]:
    from gaitgraph.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["train", "rl", *args])
    return exc.value.code, capsys.readouterr().err


def _spec(tmp_path, name: str, variables: dict, factors: list) -> str:
    path = tmp_path / name
    path.write_text(json.dumps({"variables": variables, "contexts": ["E", "B", "wind"],
                                "factors": factors}))  # fmt: skip
    return str(path)


def test_cli_bad_configs_exit_2_with_one_line(tmp_path, capsys):
    out = str(tmp_path / "out")
    code, err = _cli(capsys, "--graph", "fig6", "--out", out)
    assert code == 2 and "neither a preset" in err and len(err.strip().splitlines()) == 1
    table = {"name": "t", "scope": ["x"], "kind": "table", "log_potential": [0.0, 1.0]}
    not_gait = _spec(tmp_path, "x.json", {"x": [0, 1]}, [table])
    code, err = _cli(capsys, "--graph", not_gait, "--out", out)
    assert code == 2 and "variable 'x' is not a gait parameter" in err
    neural = {"name": "h", "scope": ["h"], "context": ["wind"], "kind": "neural", "hidden": []}
    windy = _spec(tmp_path, "wind.json", {"h": [0.12, 0.16]}, [neural])
    code, err = _cli(capsys, "--graph", windy, "--init", "random", "--out", out)
    assert code == 2 and "needs context 'wind'" in err and "Traceback" not in err
    config = tmp_path / "rl.toml"
    config.write_text("[rl.ppo]\nlearning_rate = -1.0\n")
    code, err = _cli(capsys, "--config", str(config), "--out", out)
    assert code == 2 and "ppo.learning_rate" in err
    config.write_text("[ppo]\nupdates = 1\n")
    code, err = _cli(capsys, "--config", str(config), "--out", out)
    assert code == 2 and "unknown table [ppo]" in err
    config.write_text('[rl.env]\nbenchmark = "missing.toml"\n')
    code, err = _cli(capsys, "--config", str(config), "--out", out)
    assert code == 2 and "benchmark: no such file" in err


def test_shipped_config_trains_on_the_benchmark_terrain():
    from pathlib import Path

    from gaitgraph.rl_config import read_rl_config
    from sim.world.terrain import TerrainConfig
    from training.rl import env_kwargs

    config = RLConfig.from_dict(
        read_rl_config(str(Path(__file__).parents[2] / "configs" / "rl.toml"))
    )
    assert config.graph == "fig5" and config.init == "shipped"
    assert len(config.variants) == 33  # 3 paths x (flat + 2 families x 5 levels)
    kwargs = env_kwargs(config.variants[-1], "proposed")
    assert kwargs["terrain"] == TerrainConfig(
        kind="boards", obstacle_height_m=0.25, board_spacing_m=(0.6, 1.2)
    )
    assert kwargs["terrain_label"] == "boards@0.25" and kwargs["perception"] == "depth_camera"
    assert kwargs["formulation"] == "proposed"
    used = {v for u in range(3) for _, _, v in episode_seeds(config, u)}
    assert used == set(range(33))  # updates cycle through every variant
    with pytest.raises(ValueError, match=r"env.variants\[2\].terrain: .*heigth"):
        env_kwargs({"terrain": {"kind": "flat", "heigth": 1}}, None, 2)
    with pytest.raises(ValueError, match="either variants or paths x terrains"):
        RLConfig.from_dict({"env": {"paths": [1], "variants": [{}]}})


def _env_config(**kw) -> RLConfig:
    settings = dict(updates=1, episodes_per_update=2, epochs=1, minibatch_size=4, seed=3)
    variants = ({"path": 1, "terrain": "flat", "time_limit_s": 3.0},)
    return RLConfig(graph="fig5", init="shipped", variants=variants, executor="serial",
                    ppo=PPOConfig(**{**settings, **kw}))  # fmt: skip


@pytest.fixture(scope="module")
def serial_env_run(tmp_path_factory):
    """One serial fine-tune in the env (its folder, its summary): the reference the
    process and ray executors are compared with."""
    folder = tmp_path_factory.mktemp("rl_serial")
    return folder, train_rl(_env_config(), folder)


def test_fine_tune_in_the_path_following_env(serial_env_run):
    from sim.control.inference_controllers import make_proposed
    from training.models import load_pretrained

    folder, summary = serial_env_run
    row = summary["log"]
    assert row["episodes"] == 2 and row["decisions"] == 6  # 3 decisions of 1 s each
    shipped = {f.name: f for f in load_pretrained("fig5").neural_factors()}
    tuned = make_proposed(graph_file=str(folder / "policy.json")).graph
    # one epoch over 6 decisions in minibatches of 4: two Adam steps, each moving a weight
    # by at most about the learning rate (|m̂ / sqrt(v̂)| <= 1 for two steps of one sign),
    # so every factor that took part moves, and none further than 2 x 3e-4
    config = _env_config().ppo
    steps = config.epochs * -(-row["decisions"] // config.minibatch_size)
    assert steps == 2
    bound = steps * config.learning_rate * 1.001
    for f in tuned.neural_factors():
        deltas = [
            float((a - b).detach().abs().max())
            for a, b in zip(f.network.parameters(), shipped[f.name].network.parameters())
        ]
        assert max(deltas) > 0.0, f"factor {f.name} did not move"
        assert max(deltas) <= bound, (f.name, max(deltas), bound)
    assert sorted(shipped) == sorted(f.name for f in tuned.neural_factors())


@pytest.mark.slow
def test_process_workers_give_the_serial_result(serial_env_run, tmp_path):
    from dataclasses import replace

    got = train_rl(replace(_env_config(), executor="process", workers=2), tmp_path / "process")
    a, b = _weights(serial_env_run[0]), _weights(tmp_path / "process")
    assert sorted(a) == sorted(b) and len(a) > 0
    for key in a:
        assert torch.equal(a[key], b[key]), key
    assert _log_rows(tmp_path / "process") == _log_rows(serial_env_run[0])
    row, want = got["log"], serial_env_run[1]["log"]
    assert {k: v for k, v in row.items() if k != "wall_s"} == {
        k: v for k, v in want.items() if k != "wall_s"
    }


def _descendants(root: int) -> set[tuple[int, int]]:
    """(pid, start time) of every live process below ``root`` (Linux /proc; the start
    time tells a reused pid apart)."""
    parent, start = {}, {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:  # ended while we looked
            continue
        fields = text[text.rindex(")") + 2 :].split()  # after "pid (comm) "
        if fields[0] != "Z":
            pid = int(stat.parent.name)
            parent[pid], start[pid] = int(fields[1]), int(fields[19])
    found, frontier = set(), {root}
    while frontier:
        frontier = {pid for pid, ppid in parent.items() if ppid in frontier} - found
        found |= frontier
    return {(pid, start[pid]) for pid in found}


def _alive(processes: set[tuple[int, int]]) -> set[tuple[int, int]]:
    alive = set()
    for pid, started in processes:
        try:
            text = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2 :].split()
        if fields[0] != "Z" and int(fields[19]) == started:
            alive.add((pid, started))
    return alive


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_ray_executor_gives_the_serial_result_and_leaves_no_process(serial_env_run, tmp_path):
    ray = pytest.importorskip("ray")
    import os
    import threading
    import time
    from dataclasses import replace

    serial, summary = serial_env_run
    # every process the local cluster starts (gcs, raylet, workers) is seen while it runs;
    # those alive before (e.g. multiprocessing's resource tracker of an earlier test) are not
    before = _descendants(os.getpid())
    seen: set[tuple[int, int]] = set()
    running = threading.Event()
    running.set()

    def watch() -> None:
        while running.is_set():
            seen.update(_descendants(os.getpid()))
            time.sleep(0.2)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        # one worker: the serial comparison of several workers is the process test's;
        # this one's point is the ray path and the cluster the runner owns
        got = train_rl(replace(_env_config(), executor="ray", workers=1), tmp_path / "ray")
    finally:
        running.clear()
        watcher.join()
    seen -= before
    a, b = _weights(serial), _weights(tmp_path / "ray")
    assert sorted(a) == sorted(b)
    for key in a:
        assert torch.equal(a[key], b[key]), key
    row, want = got["log"], summary["log"]
    assert {k: v for k, v in row.items() if k != "wall_s"} == {
        k: v for k, v in want.items() if k != "wall_s"
    }
    assert (tmp_path / "ray" / "policy.safetensors").read_bytes() == (
        serial / "policy.safetensors"
    ).read_bytes()
    # the runner owned the local cluster: it is shut down, its processes gone
    assert not ray.is_initialized()
    assert len(seen) >= 2, "the watcher saw no ray processes"
    deadline = time.monotonic() + 30.0  # ray's shutdown alone took 5-7 s under load
    while _alive(seen) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(seen), f"ray processes left running: {sorted(_alive(seen))}"


@pytest.mark.slow
def test_sigint_keeps_every_finished_update_and_resume_finishes(tmp_path, cli_main):
    import signal
    import subprocess
    import sys
    import time

    config = tmp_path / "rl.toml"
    config.write_text(
        '[rl]\nexecutor = "process"\nworkers = 1\n'
        '[rl.env]\nvariants = [{ path = 1, terrain = "flat", time_limit_s = 2.0 }]\n'
        "[rl.ppo]\nupdates = 50\nepisodes_per_update = 1\nminibatch_size = 2\n"
    )
    out = tmp_path / "out"
    args = [sys.executable, "-m", "gaitgraph.cli", "train", "rl", "--config", str(config),
            "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while not (out / "log.csv").exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert (out / "log.csv").exists(), "no update finished"
    proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=60)
    # 30 s, as the CLI's exit guards allow under load (SPEC §9's 5 s is make bench's)
    assert proc.returncode == 130 and time.monotonic() - t0 < 30
    assert "resume with:" in err and "--resume" in err
    done = len((out / "log.csv").read_text().splitlines()) - 1
    assert done >= 1 and len(json.loads(_meta(out)["log"])) == done
    # the resume in this process (the console script's main, tests/conftest.py), serially:
    # the executor is not a setting a resume must keep (test_process_workers_... and
    # test_ray_executor_... show it changes no result), and a process worker would be one
    # more fresh interpreter importing torch
    code, _, err = cli_main(*args[3:], "--resume", "--updates", str(done + 1),
                            "--executor", "serial")  # fmt: skip
    assert code == 0, err
    assert len((out / "log.csv").read_text().splitlines()) - 1 == done + 1


def _meta(directory) -> dict:
    from safetensors import safe_open

    with safe_open(str(directory / "checkpoint.safetensors"), "pt") as f:
        return f.metadata()
