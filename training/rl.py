"""PPO for a factor graph policy in the path-following environment (SPEC §7.2).

The policy is :class:`training.policy.GraphPolicy` (the graph itself: exact sampling,
log π and entropy by sum-product elimination); a small value network on the flattened
observation is the baseline. One *update*:

1. ``episodes_per_update`` episodes run through :class:`sim.episodes.runner.Runner` (process by
   default, ray optional). Each task carries the graph's spec (plain data) and its
   weights as **safetensors bytes**; the worker builds the env with
   ``gymnasium.make(env_id, **variant)`` and a fresh policy from them (nothing pickled
   but plain data), and executes π's draws: the parameters walked in training are
   samples, not the MAP.
2. Advantages by generalized advantage estimation
   (``torchrl.objectives.value.functional.generalized_advantage_estimate``) over the
   decisions of all episodes laid end to end (``done`` cuts the traces; a truncated
   episode bootstraps from the value of its last observation, a terminated one does not).
3. ``epochs`` passes of the clipped PPO objective over seeded minibatches, with an
   entropy bonus (π's exact entropy) and a squared-error value loss, one Adam.
4. An atomic checkpoint (one safetensors file: weights, value network, Adam state, the
   log; temp file + fsync + rename), the CSV log, the learning-curve PNG and the graph as
   an ordinary spec + safetensors (``policy.json``) that ``gaitgraph evaluate --graph
   proposed=DIR/policy.json`` accepts.

Seeds. Everything random derives from ``seed``: the value network's initial weights,
the minibatch order of update u and epoch e (``SeedSequence([seed, u, e])``), and for
episode k of update u the env's reset seed ``2**32 + SeedSequence([seed, u, k])`` and
π's sampling seed ``SeedSequence([seed, u, k, 1])``. Evaluation episode seeds are 32-bit
(``SeedSequence([seed, r]).generate_state(1)[0]`` in ``gaitgraph evaluate``), so training
seeds, all ≥ 2**32, are disjoint from every evaluation seed by construction. A resumed
run recomputes exactly what the uninterrupted run would have: same weights.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from training.atomic import write_atomic
from training.learning_curve import plot_learning_curve, schedule_period
from training.policy import ENV_SCALAR_OBSERVATIONS, GraphPolicy
from training.ppo import Batch, PPOConfig, ValueNetwork, make_optimizer, ppo_update, seed_of

__all__ = [
    "ENV_ID",
    "PolicyEpisodes",
    "RLConfig",
    "env_kwargs",
    "episode_seeds",
    "observation_features",
    "plot_learning_curve",
    "train_rl",
]

ENV_ID = "gaitgraph/PathFollowing-v0"
_TRAIN_SEED_BASE = 2**32
LOG_COLUMNS = (
    "update", "episodes", "decisions", "mean_return", "success_rate", "mean_length",
    "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction", "wall_s",
)  # fmt: skip


@dataclass(frozen=True)
class RLConfig:
    """A training run: the graph, the env, the learner and the executor.

    ==============  ===========================================================
    graph           ``fig5``, ``kent2021`` or a spec file
    init            ``shipped`` (trained weights) or ``random`` (seeded networks)
    env_id          Gymnasium id of the environment (:data:`ENV_ID`)
    variants        list of ``gymnasium.make`` keyword tables (path, terrain, ...;
                    a ``terrain`` table is a ``sim.world.terrain.TerrainConfig``); in TOML
                    also ``paths`` × ``terrains`` (+ ``common`` keywords). Episode k
                    of update u runs ``variants[(u · episodes_per_update + k) % len]``
    fixed           parameter → value for gait parameters the graph lacks
    formulation     CPG formulation the env runs (``proposed``/``legacy``); default:
                    the preset's (fig5 → proposed, kent2021 → legacy), else the env's
    executor        ``process`` (default), ``serial`` or ``ray``; ``workers``,
                    ``ray_address`` as :class:`sim.episodes.runner.Runner`
    ppo             :class:`PPOConfig`
    ==============  ===========================================================
    """

    graph: str = "fig5"
    init: str = "shipped"
    env_id: str = ENV_ID
    variants: tuple[tuple[tuple[str, Any], ...], ...] = ((("path", 1), ("terrain", "nonflat")),)
    fixed: tuple[tuple[str, float], ...] = (("d", 2.0),)
    formulation: str | None = None
    executor: str = "process"
    workers: int | None = None
    ray_address: str | None = None
    ppo: PPOConfig = field(default_factory=PPOConfig)

    def __post_init__(self) -> None:
        if self.init not in ("shipped", "random"):
            raise ValueError(f"init: expected 'shipped' or 'random', got {self.init!r}")
        variants = tuple(_frozen(v, "variants") for v in self.variants)
        if not variants:
            raise ValueError("env.variants: needs at least one environment variant")
        object.__setattr__(self, "variants", variants)
        object.__setattr__(self, "fixed", _frozen(self.fixed, "fixed"))
        if self.formulation is not None and self.formulation not in ("proposed", "legacy"):
            raise ValueError(
                f"formulation: expected 'proposed' or 'legacy', got {self.formulation!r}"
            )
        from sim.episodes.runner import EXECUTORS

        if self.executor not in EXECUTORS:
            raise ValueError(f"executor: {self.executor!r} is not one of {', '.join(EXECUTORS)}")

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["variants"] = [dict(v) for v in self.variants]
        out["fixed"] = dict(self.fixed)
        out["ppo"]["value_hidden"] = list(self.ppo.value_hidden)
        return out

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> RLConfig:
        """From the TOML tables ``[rl]``, ``[rl.env]``, ``[rl.ppo]`` (docs/training.md)."""
        data = dict(data)
        env = dict(data.pop("env", {}))
        ppo = dict(data.pop("ppo", {}))
        known = {f.name for f in fields(RLConfig)} - {"ppo", "variants", "env_id"}
        bad = sorted(set(data) - known)
        if bad:
            raise ValueError(f"rl: unknown key {bad[0]!r} (known: {', '.join(sorted(known))})")
        env_known = {"id", "variants", "paths", "terrains", "common"}
        bad = sorted(set(env) - env_known)
        if bad:
            raise ValueError(
                f"rl.env: unknown key {bad[0]!r} (known: {', '.join(sorted(env_known))})"
            )
        if "paths" in env or "terrains" in env:
            if "variants" in env:
                raise ValueError("rl.env: give either variants or paths x terrains, not both")
            common = dict(env.get("common", {}))
            env["variants"] = [
                {**common, "path": p, "terrain": t}
                for t in env.get("terrains", ["nonflat"])
                for p in env.get("paths", [1])
            ]
        ppo_known = {f.name for f in fields(PPOConfig)}
        bad = sorted(set(ppo) - ppo_known)
        if bad:
            raise ValueError(
                f"rl.ppo: unknown key {bad[0]!r} (known: {', '.join(sorted(ppo_known))})"
            )
        if "value_hidden" in ppo:
            ppo["value_hidden"] = tuple(ppo["value_hidden"])
        kwargs = dict(data)
        if "fixed" in kwargs:
            kwargs["fixed"] = tuple(dict(kwargs["fixed"]).items())
        if "id" in env:
            kwargs["env_id"] = env["id"]
        if "variants" in env:
            kwargs["variants"] = tuple(tuple(dict(v).items()) for v in env["variants"])
        return RLConfig(**kwargs, ppo=PPOConfig(**ppo))


def _frozen(items: Any, name: str) -> tuple[tuple[str, Any], ...]:
    if isinstance(items, Mapping):
        items = items.items()
    try:
        return tuple(sorted((str(k), v) for k, v in items))
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a table of name = value, got {items!r}") from None


def observation_features(observation: Mapping[str, Any]) -> np.ndarray:
    """The observation flattened for the value network: entries in sorted key order,
    each as float64 ``reshape(-1)`` (shape ``(F,)``)."""
    parts = [np.asarray(observation[k], dtype=np.float64).reshape(-1) for k in sorted(observation)]
    return np.concatenate(parts) if parts else np.zeros(0)


# -- episodes (run in the workers) ------------------------------------------------------
@dataclass(frozen=True)
class PolicyEpisodes:
    """A worker's unit of work: episodes of π in the env (plain data and bytes only).

    ``episodes``: ((reset seed, sampling seed, variant index), ...). ``run()`` returns
    one dict per episode with numpy arrays per decision (see :func:`_run_episode`).
    """

    spec: str  # the graph's spec as JSON text (pgm.spec.graph_to_spec)
    weights: bytes  # safetensors bytes of the neural factors
    env_id: str
    variants: tuple[tuple[tuple[str, Any], ...], ...]
    fixed: tuple[tuple[str, float], ...]
    episodes: tuple[tuple[int, int, int], ...]
    formulation: str | None = None  # passed to gymnasium.make when set
    # the graph's training range of E (m) and B (1/m): (name, (lo, hi)), ...
    context_range: tuple[tuple[str, tuple[float, float]], ...] = ()

    def run(self) -> list[dict[str, Any]]:
        import gymnasium

        from pgm.spec import graph_from_spec

        _ensure_registered(self.env_id)
        threads = torch.get_num_threads()
        # the factor networks are tiny: intra-op threads only contend with the physics
        torch.set_num_threads(1)
        graph = graph_from_spec(json.loads(self.spec))
        envs: dict[int, Any] = {}
        out = []
        try:
            policy = None
            for reset_seed, sample_seed, variant in self.episodes:
                if variant not in envs:
                    kwargs = env_kwargs(self.variants[variant], self.formulation, variant)
                    envs[variant] = gymnasium.make(self.env_id, **kwargs)
                env = envs[variant]
                if policy is None:
                    keys = _scalar_keys(env.observation_space)
                    policy = GraphPolicy(graph, keys, fixed=dict(self.fixed),
                                         context_range=dict(self.context_range))  # fmt: skip
                    policy.load_weights_bytes(self.weights)
                out.append(_run_episode(env, policy, reset_seed, sample_seed))
        finally:
            for env in envs.values():
                env.close()
            torch.set_num_threads(threads)
        return out


def env_kwargs(variant: Any, formulation: str | None, index: int = 0) -> dict[str, Any]:
    """``gymnasium.make`` keywords of a variant: a ``terrain`` table becomes a
    :class:`sim.world.terrain.TerrainConfig`; ``formulation`` is added unless the variant sets
    it."""
    kwargs = dict(variant)
    terrain = kwargs.get("terrain")
    if isinstance(terrain, Mapping):
        from sim.world.terrain import TerrainConfig

        # TOML and JSON give lists where TerrainConfig keeps (min, max) tuples
        table = {k: tuple(v) if isinstance(v, list) else v for k, v in terrain.items()}
        try:
            kwargs["terrain"] = TerrainConfig(**table)
        except TypeError as exc:
            raise ValueError(f"env.variants[{index}].terrain: {exc}") from None
    if formulation is not None:
        kwargs.setdefault("formulation", formulation)
    return kwargs


def _ensure_registered(env_id: str) -> None:
    import gymnasium

    if env_id in gymnasium.registry:
        return
    module, _, name = env_id.rpartition(":")
    if module:  # gymnasium's "module:Env-v0" form: importing the module registers it
        import importlib

        try:
            importlib.import_module(module)
        except ModuleNotFoundError:
            raise ValueError(f"env.id: no module {module!r} to register {name!r}") from None
        if name in gymnasium.registry:
            return
    if env_id == ENV_ID:
        try:
            import sim.episodes.env  # noqa: F401 - registers gaitgraph/PathFollowing-v0
        except ModuleNotFoundError:
            pass
    if env_id not in gymnasium.registry:
        raise ValueError(
            f"env.id: {env_id!r} is not a registered Gymnasium environment "
            "(gaitgraph/PathFollowing-v0 comes with sim.episodes.env)"
        )


def _scalar_keys(space: Any) -> tuple[str, ...]:
    spaces = getattr(space, "spaces", None)
    if not isinstance(spaces, Mapping):
        raise ValueError("env: the observation space must be a gymnasium Dict space")
    return tuple(k for k, s in spaces.items() if int(np.prod(getattr(s, "shape", ()) or (1,))) == 1)


def _run_episode(env, policy: GraphPolicy, reset_seed: int, sample_seed: int) -> dict[str, Any]:
    """One episode of π's draws: per decision features, context, indices, log π, reward."""
    generator = torch.Generator().manual_seed(int(sample_seed))
    obs, _ = env.reset(seed=int(reset_seed))
    feats, next_feats, ctx, idx, logp, rewards = [], [], [], [], [], []
    terminated = truncated = False
    info: dict = {}
    while not (terminated or truncated):
        decision = policy.act(obs, generator)
        next_obs, reward, terminated, truncated, info = env.step(decision["action"])
        feats.append(observation_features(obs))
        next_feats.append(observation_features(next_obs))
        ctx.append([decision["context"][c] for c in policy.contexts])
        idx.append(decision["indices"])
        logp.append(decision["log_prob"])
        rewards.append(float(reward))
        obs = next_obs
    n = len(rewards)
    return {
        "features": np.asarray(feats, dtype=np.float64),
        "next_features": np.asarray(next_feats, dtype=np.float64),
        "contexts": np.asarray(ctx, dtype=np.float64).reshape(n, len(policy.contexts)),
        "indices": np.asarray(idx, dtype=np.int64),
        "log_prob": np.asarray(logp, dtype=np.float64),
        "rewards": np.asarray(rewards, dtype=np.float64),
        "terminated": bool(terminated),
        # PathFollowingEnv's last info names the failure (None on success)
        "success": bool(terminated) and info.get("failure_reason", "unknown") is None,
        "return": float(np.sum(rewards)),
    }


def episode_seeds(config: RLConfig, update: int) -> list[tuple[int, int, int]]:
    """(reset seed, sampling seed, variant) of every episode of ``update`` (docstring)."""
    seed = config.ppo.seed
    return [
        (
            _TRAIN_SEED_BASE + seed_of(seed, update, k),
            seed_of(seed, update, k, 1),
            (update * config.ppo.episodes_per_update + k) % len(config.variants),
        )
        for k in range(config.ppo.episodes_per_update)
    ]


# -- checkpoints -----------------------------------------------------------------------


def _checkpoint_bytes(policy, value, optimizer, log: list[dict], config: RLConfig) -> bytes:
    from safetensors.torch import save

    tensors = {f"policy/{k}": v for k, v in policy.weights_tensors().items()}
    tensors.update({f"value/{k}": v.detach().clone() for k, v in value.state_dict().items()})
    state = optimizer.state_dict()
    for pid, s in state["state"].items():
        for name, t in s.items():
            tensors[f"adam/{pid}/{name}"] = torch.as_tensor(t).detach().clone().contiguous()
    meta = {"format": "gaitgraph-rl-checkpoint/1", "config": json.dumps(_resume_key(config)),
            "log": json.dumps(log)}  # fmt: skip
    return save(tensors, metadata=meta)


def _resume_key(config: RLConfig) -> dict[str, Any]:
    """The settings a checkpoint must share with the run that resumes it (all but
    ``updates`` and the executor, which change neither the seeds nor the math)."""
    d = config.as_dict()
    for k in ("executor", "workers", "ray_address"):
        d.pop(k)
    d["ppo"].pop("updates")
    return d


def _load_checkpoint(path: Path, policy, value, optimizer, config: RLConfig) -> list[dict]:
    from safetensors import safe_open
    from safetensors.torch import load

    data = path.read_bytes()
    try:
        tensors = load(data)
        with safe_open(str(path), "pt") as f:
            meta = f.metadata() or {}
    except Exception as exc:  # noqa: BLE001 - safetensors raises its own types
        raise ValueError(f"checkpoint {path}: not a readable checkpoint ({exc})") from None
    if meta.get("format") != "gaitgraph-rl-checkpoint/1":
        raise ValueError(f"checkpoint {path}: not a gaitgraph RL checkpoint")
    saved = json.loads(meta["config"])
    want = json.loads(json.dumps(_resume_key(config)))  # tuples compare as saved lists
    for key in sorted(set(saved) | set(want)):
        if saved.get(key) != want.get(key):
            raise ValueError(
                f"--resume: the checkpoint in {path.parent} was made with other settings "
                f"({key}: {saved.get(key)!r}, now {want.get(key)!r})"
            )
    from safetensors.torch import save

    policy.load_weights_bytes(
        save({k[7:]: v for k, v in tensors.items() if k.startswith("policy/")})
    )
    value.load_state_dict({k[6:]: v for k, v in tensors.items() if k.startswith("value/")})
    state = optimizer.state_dict()
    adam: dict[int, dict[str, torch.Tensor]] = {}
    for k, v in tensors.items():
        if k.startswith("adam/"):
            _, pid, name = k.split("/")
            adam.setdefault(int(pid), {})[name] = v
    state["state"] = adam
    optimizer.load_state_dict(state)
    return json.loads(meta["log"])


# -- the run ---------------------------------------------------------------------------
def train_rl(
    config: RLConfig,
    out_dir: str | Path,
    resume: bool = False,
    progress: Callable[[dict], None] | None = None,
    graph=None,
    on_start: Callable[[int, int], None] | None = None,
    deferred: Callable[[], Any] | None = None,
) -> dict[str, Any]:
    """Train; write DIR/{checkpoint.safetensors, log.csv, learning_curve.png, policy.json}.

    ``graph``: the graph to train (default: :func:`training.policy.load_policy_graph` of
    ``config.graph``/``config.init`` with ``config.ppo.seed``). ``progress(row)`` is
    called after every update with its log row, ``on_start(done, total)`` once the
    set-up has succeeded (e.g. to open a progress bar). ``deferred()``, a context
    manager factory, guards the writes after each update (an interrupt waits for them:
    ``gaitgraph.interrupts``). Returns a summary.
    """
    from pgm.spec import graph_to_spec, save_graph
    from training.models import PRESETS
    from training.policy import load_policy_graph

    try:
        import torchrl.objectives.value.functional  # noqa: F401 - the GAE of training.ppo
    except ImportError:
        raise ValueError(
            "train rl needs torchrl (pip install 'gaitgraph[rl]'): its advantage estimator"
        ) from None
    out = Path(out_dir)
    checkpoint = out / "checkpoint.safetensors"
    if checkpoint.exists() and not resume:
        raise ValueError(f"--out: {out} already holds a run (pass --resume, or another --out)")
    formulation = config.formulation
    if graph is None:
        graph = load_policy_graph(config.graph, config.init, seed=config.ppo.seed)
        if formulation is None and config.graph in PRESETS:
            formulation = PRESETS[config.graph].formulation
    try:
        _ensure_registered(config.env_id)
    except ValueError:  # report a graph that cannot be a policy first
        GraphPolicy(graph, ENV_SCALAR_OBSERVATIONS, fixed=dict(config.fixed))
        raise

    keys, sample_obs = _probe_variants(config, formulation)
    context_range = graph_context_range(config.graph)
    policy = GraphPolicy(graph, keys, fixed=dict(config.fixed), context_range=context_range)
    value = ValueNetwork(observation_features(sample_obs).size, config.ppo.value_hidden,
                         seed_of(config.ppo.seed, 2**31 - 1))  # fmt: skip
    optimizer = make_optimizer(policy, value, config.ppo)
    log: list[dict] = []
    if resume and checkpoint.exists():
        log = _load_checkpoint(checkpoint, policy, value, optimizer, config)
    spec_text = json.dumps(graph_to_spec(graph))
    out.mkdir(parents=True, exist_ok=True)
    if on_start:
        on_start(len(log), config.ppo.updates)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny networks: threads cost more than they give (measured)
    try:
        _train_loop(config, out, policy, value, optimizer, log, spec_text, formulation, progress,
                    deferred or contextlib.nullcontext)  # fmt: skip
        _write_policy_report(out, config, context_range)
    finally:
        torch.set_num_threads(threads)
    _write_log(out / "log.csv", log)
    save_graph(graph, out / "policy.json")
    plot_learning_curve(log, out / "learning_curve.png", _curve_block(config))
    return {"out": str(out), "updates": len(log), "policy": str(out / "policy.json"),
            "log": log[-1] if log else None}  # fmt: skip


def graph_context_range(graph: str) -> dict[str, tuple[float, float]]:
    """The contexts' training range of ``graph`` (a preset or a spec file): the range its
    fit report records (``sim.control.inference_controllers.trained_context_range``), so
    the policy clips E and |B| as the controller built from the same graph does."""
    from sim.control.inference_controllers import trained_context_range
    from training.models import PRESETS, pretrained_path

    return trained_context_range(pretrained_path(graph) if graph in PRESETS else graph)


def _write_policy_report(out: Path, config: RLConfig, context_range) -> None:
    """``policy.fit.json`` beside ``policy.json``: the trained range travels with the
    fine-tuned graph (a controller built from it clips as the policy did)."""
    report = {
        "what": f"RL fine-tune of {config.graph} (gaitgraph train rl)",
        "context_range": {k: [float(lo), float(hi)] for k, (lo, hi) in context_range.items()},
    }
    write_atomic(out / "policy.fit.json", (json.dumps(report, indent=2) + "\n").encode())


def _probe_variants(config: RLConfig, formulation: str | None) -> tuple[tuple[str, ...], dict]:
    """Build every variant's env once (bad keywords are named), return the first's
    scalar observation keys and a sample observation."""
    import gymnasium

    keys: tuple[str, ...] = ()
    sample: dict = {}
    for i, variant in enumerate(config.variants):
        kwargs = env_kwargs(variant, formulation, i)
        try:
            env = gymnasium.make(config.env_id, **kwargs)
        except TypeError as exc:
            raise ValueError(f"env.variants[{i}]: {exc}") from None
        try:
            if i == 0:
                keys = _scalar_keys(env.observation_space)
                sample = env.observation_space.sample()
        finally:
            env.close()
    return keys, sample


def _train_loop(
    config, out, policy, value, optimizer, log, spec, formulation, progress, deferred
) -> None:
    """Updates ``len(log)`` .. ``config.ppo.updates - 1`` (each checkpointed)."""
    import time

    from pgm.spec import save_graph
    from sim.episodes.runner import Runner

    checkpoint = out / "checkpoint.safetensors"
    with Runner(config.executor, config.workers, config.ray_address) as runner:
        for update in range(len(log), config.ppo.updates):
            t0 = time.perf_counter()
            seeds = episode_seeds(config, update)
            chunks = max(1, min(runner.workers, len(seeds)))
            weights = policy.weights_bytes()
            tasks = [
                PolicyEpisodes(
                    spec,
                    weights,
                    config.env_id,
                    config.variants,
                    config.fixed,
                    tuple(seeds[i::chunks]),
                    formulation,
                    tuple(sorted(policy.context_range.items())),
                )  # fmt: skip
                for i in range(chunks)
            ]
            results = runner.map(tasks)
            episodes = [None] * len(seeds)
            for i, chunk in enumerate(results):  # back to episode order
                for j, e in enumerate(chunk):
                    episodes[i + j * chunks] = e
            batch = Batch.from_episodes(episodes)
            stats = ppo_update(policy, value, optimizer, batch, config.ppo, update)
            row = {
                "update": update + 1,
                "episodes": len(episodes),
                "decisions": int(batch.rewards.shape[0]),
                "mean_return": float(np.mean([e["return"] for e in episodes])),
                "success_rate": float(np.mean([e["success"] for e in episodes])),
                "mean_length": float(np.mean([len(e["rewards"]) for e in episodes])),
                **stats,
                "wall_s": time.perf_counter() - t0,
            }
            with deferred():  # an interrupt lands after the update's files, not inside
                log.append(row)
                write_atomic(checkpoint, _checkpoint_bytes(policy, value, optimizer, log, config))
                _write_log(out / "log.csv", log)
                save_graph(policy.graph, out / "policy.json")
                # Every update, so an interrupted run has its curve too (~0.2 s); inside
                # the deferred block: a signal landing in matplotlib's import breaks it.
                plot_learning_curve(log, out / "learning_curve.png", _curve_block(config))
            if progress:
                progress(row)


def _curve_block(config: RLConfig) -> int:
    """Updates per block of the learning curve: the terrain schedule's period."""
    return schedule_period(config.ppo.episodes_per_update, len(config.variants))


def _write_log(path: Path, log: Sequence[Mapping[str, Any]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(LOG_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in log:
        writer.writerow({k: row.get(k) for k in LOG_COLUMNS})
    write_atomic(path, buf.getvalue().encode())
