"""Controllers that infer CPG parameters with a factor graph (SPEC §6.7, paper §III).

``kent2021`` (Kent et al. [7]): at every replan, the MAP of the kent2021 graph given
E and |B|, executed on the **legacy** CPG, no convergence filter.

``proposed`` (the paper): the top-k candidates of the fig5 graph (beam search by
default), each simulated from the *current* oscillator state to its convergence time
T_P (:func:`cpg.convergence_times`); candidates with no T_P within the horizon are
removed and the rest scored s(P) = w_p·p(P) + w_t·(horizon − T_P), p normalised over
the candidate set (:func:`cpg.candidate_scores`); the best is executed on the
**proposed** CPG.

How many candidates (``top_k``, default 4, the 4 best of the width-16 beam): p is
normalised over the k candidates, so it shrinks like 1/k while the time term
w_t·(2 − T_P) does not (0–0.2 with the paper's weights). With k = 16 (p ≈ 0.06 each) the
time term decides: the running gait, T_P = 0, or any fast-converging low-probability
candidate wins, whatever its fit to the new B. k was chosen among 4, 8 and 16 on
development seeds, not the evaluation's (docs/results.md, "Choosing k").

Shared conventions
==================  ================================================================
graph_file          spec file of the trained graph (pgm's format; weights beside it).
                    ``gaitgraph evaluate`` passes the shipped model of
                    ``training/data/models``; from Python pass
                    ``str(training.models.pretrained_path("fig5"))``.
negative curvature  the graph is asked for |B|; for B < 0 the answer is mirrored left
                    to right (:meth:`cpg.GaitParams.mirrored`, SPEC §3)
context range       E and |B| are clipped to the range the graph was trained on
                    (``context_range``; default: the range its fit report records,
                    ``<spec stem>.fit.json``'s ``context_range``, written by
                    ``gaitgraph train fit`` from the mapping's rows; without one
                    E ∈ [0, 0.1] m, |B| ∈ [0, 1] 1/m, the paper-range mapping's):
                    the networks are not trusted to extrapolate
curvature feedback  off by default (``curvature_gain = 0``): pure pursuit's B reaches
                    the graph directly, as in the paper's loop (SPEC §6.12). Our addition
                    (:mod:`sim.control.curvature_feedback`, e.g. ``curvature_gain = 0.5``)
                    corrects B by the curvature walked since the last replan; it is a
                    variant reported for every controller (the baseline takes it too),
                    never the primary result (docs/results.md, configs/ablation.toml)
missing d           a graph without ``d`` (kent2021) gets d = 2 (ellipse)
no survivor         (proposed) if no candidate converges within the horizon, the
                    running parameters are kept (recorded as ``info.kept = True``);
                    at t = 0 (no running CPG yet) every candidate starts on its own
                    limit cycle, T_P = 0, and the most probable one is executed
==================  ================================================================
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from sim.control.controllers import Observation, Plan
from sim.control.curvature_feedback import CurvatureFeedback, CurvatureFeedbackConfig

__all__ = ["InferenceController", "make_kent2021", "make_proposed", "trained_context_range"]

_DEFAULT_RANGE = {"E": (0.0, 0.1), "B": (0.0, 1.0)}


def _content_digest(spec: Path) -> str:
    """sha256 over the spec file and the files beside it with its stem (its weights)."""
    digest = hashlib.sha256(spec.read_bytes())
    for sibling in sorted(spec.parent.glob(spec.stem + ".*")):
        if sibling != spec and sibling.is_file():
            digest.update(sibling.name.encode())
            digest.update(sibling.read_bytes())
    return digest.hexdigest()


def trained_context_range(graph_file: Any) -> dict[str, tuple[float, float]]:
    """The contexts' range a trained graph was fitted on: ``context_range`` of the fit
    report beside its spec (``fig5.json`` → ``fig5.fit.json``), name → (lo, hi), E in m,
    B in 1/m; the paper-range default for a spec without one (a report written before
    reports recorded it, or a graph not fitted by ``gaitgraph train fit``)."""
    default = dict(_DEFAULT_RANGE)
    if graph_file is None:
        return default
    report = Path(str(graph_file)).with_suffix(".fit.json")
    if not report.is_file():
        return default
    try:
        recorded = json.loads(report.read_text()).get("context_range") or {}
    except (OSError, ValueError, AttributeError) as exc:
        raise ValueError(f"{report}: not a readable fit report ({exc})") from None
    out = dict(default)
    for name, bounds in recorded.items():
        ok = isinstance(bounds, list) and len(bounds) == 2
        lo, hi = (float(b) for b in bounds) if ok else (math.nan, math.nan)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(
                f"{report}: context_range.{name}: expected [lo, hi] with lo <= hi, got {bounds!r}"
            )
        out[str(name)] = (lo, hi)
    return out


@functools.lru_cache(maxsize=8)
def _graph_for(path: str, digest: str):
    # one load per worker process and file content: episodes share the (read-only) graph;
    # a changed file has a new digest and is loaded again
    from pgm.spec import load_graph

    return load_graph(path)


def _load_graph(graph_file: Any):
    if graph_file is None:
        raise ValueError(
            "option 'graph_file' is required: the spec file of a trained graph "
            "(e.g. str(training.models.pretrained_path('fig5')))"
        )
    spec = Path(str(graph_file)).resolve()
    if not spec.is_file():
        from pgm.spec import load_graph

        return load_graph(str(graph_file))  # its own clear error for a missing file
    return _graph_for(str(spec), _content_digest(spec))


class InferenceController:
    """One class for both controllers: the filter is what tells them apart.

    ===============  =====================================================  ==========
    option           meaning                                                default
    ===============  =====================================================  ==========
    graph_file       trained graph spec (see module table)                  required
    backend          pgm backend name                                       ``beam``
    backend_options  options of the backend (e.g. ``{"width": 16}``)        none
    top_k            candidates asked for (1 = MAP); see below              4 / 1
    filter           simulate T_P and score s(P) (proposed) or not           --
    formulation      CPG formulation executed                               --
    prob_weight      w_p of s(P)                                            1.0
    time_weight      w_t of s(P) (1/s)                                      0.1
    context_range    name -> (lo, hi) clipping of E and |B|                 the fit's
    curvature_gain   gain of the curvature feedback (0 = off, the paper)    0
    cpg_config       :class:`cpg.CPGConfig` of the filter's T_P and         the env's
                     horizon (None = the observation's, i.e. the env's)
    horizon_s        the filter's horizon (s), replacing the CPG config's   None
                     (an ablation's sensitivity; the paper: 2 s)
    evidence         parameters fixed in the search, name -> value (e.g.    none
                     ``{"d": 2.0}``: the step shape fixed to the ellipse)
    filter           (factories only) simulate T_P and score s(P); False    --
                     executes the most probable candidate
    ===============  =====================================================  ==========

    Every filtered decision records (``Plan.info``) ``chosen`` (index among the
    candidates, most probable first), ``most_probable_survivor`` (None when none
    survived), ``filter_changed`` (the filter dropped the most probable candidate) and
    ``sp_changed`` (s(P)'s time term chose another survivor than the most probable one).
    """

    def __init__(
        self,
        name: str,
        formulation: str,
        use_filter: bool,
        graph_file: Any = None,
        backend: str = "beam",
        backend_options: Mapping[str, Any] | None = None,
        top_k: int = 4,
        prob_weight: float = 1.0,
        time_weight: float = 0.1,
        context_range: Mapping[str, tuple[float, float]] | None = None,
        graph: Any = None,
        cpg_config: Any = None,
        curvature_gain: float = 0.0,
        horizon_s: float | None = None,
        evidence: Mapping[str, Any] | None = None,
    ) -> None:
        from cpg import FORMULATIONS
        from pgm.infer import make_backend

        if formulation not in FORMULATIONS:
            raise ValueError(
                f"{name} controller: formulation must be one of {FORMULATIONS}, got {formulation!r}"
            )
        self.name = name
        self.formulation = formulation
        self.use_filter = bool(use_filter)
        self.graph = graph if graph is not None else _load_graph(graph_file)
        self.backend = make_backend(backend, **dict(backend_options or {}))
        if isinstance(top_k, bool) or not isinstance(top_k, int) or top_k < 1:
            raise ValueError(f"{name} controller: top_k must be a positive integer, got {top_k!r}")
        self.top_k = top_k
        self.prob_weight = float(prob_weight)
        self.time_weight = float(time_weight)
        trained = trained_context_range(graph_file) if graph is None else dict(_DEFAULT_RANGE)
        self.context_range = {**trained, **dict(context_range or {})}
        # None: the env's CPG settings (the observation's), so the filter's horizon and
        # T_P are those of the CPG the episode runs
        self.cpg_config = cpg_config
        if horizon_s is not None and not (
            isinstance(horizon_s, (int, float)) and math.isfinite(horizon_s) and horizon_s > 0
        ):
            raise ValueError(
                f"{name} controller: horizon_s must be a number > 0 (s), got {horizon_s!r}"
            )
        self.horizon_s = None if horizon_s is None else float(horizon_s)
        self.evidence = dict(evidence or {})
        self.graph.evidence_indices(self.evidence)  # an unknown name or value fails here
        self.feedback = CurvatureFeedback(CurvatureFeedbackConfig(gain=curvature_gain))
        missing = set(self.graph.contexts) - {"E", "B"}
        if missing:
            raise ValueError(f"{name} controller: the graph needs unknown contexts {missing}")

    def _context(self, observation: Observation) -> dict[str, float]:
        values = {"E": observation.E, "B": abs(observation.B)}  # B: already corrected
        out = {}
        for key, value in values.items():
            lo, hi = self.context_range[key]
            v = float(value) if math.isfinite(value) else lo
            out[key] = min(max(v, lo), hi)
        return out

    def _candidates(self, observation: Observation):
        from cpg import GaitParams
        from pgm.infer import infer

        result = infer(
            self.graph, self._context(observation), self.top_k, self.backend,
            evidence=self.evidence or None,
        )  # fmt: skip
        params = []
        for assignment in result.assignments:
            values = {"d": 2.0, **{k: float(v) for k, v in self.evidence.items()}}
            values.update({k: float(v) for k, v in assignment.items()})
            p = GaitParams.from_assignment(values)
            params.append(p.mirrored() if observation.B < 0 else p)
        return params, np.asarray(result.probs, dtype=float)

    def reset(self, seed: int) -> None:
        """A new episode: the curvature feedback forgets the last one."""
        self.feedback = CurvatureFeedback(self.feedback.config)

    def act(self, observation: Observation) -> Plan:
        from cpg import CPGConfig, candidate_scores, convergence_times

        b_query = observation.B
        if math.isfinite(observation.B):
            b_query = self.feedback.query(observation.pose, observation.B)
        observation = replace(observation, B=b_query)
        params, probs = self._candidates(observation)
        if not self.use_filter:
            return Plan(params[0], formulation=self.formulation, info={"B_query": b_query})
        cpg_config = self.cpg_config or observation.cpg_config or CPGConfig()
        if self.horizon_s is not None:
            cpg_config = replace(cpg_config, horizon_s=self.horizon_s)
        if observation.cpg_state is None:
            t_p = np.zeros(len(params))
        else:
            t_p = convergence_times(observation.cpg_state, params, self.formulation, cpg_config)
        scores = candidate_scores(
            probs, t_p, prob_weight=self.prob_weight, time_weight=self.time_weight,
            horizon_s=cpg_config.horizon_s,
        )  # fmt: skip
        alive = np.isfinite(scores)
        survivors = int(alive.sum())
        # candidates come most probable first, so the first survivor is the most probable
        first = int(np.argmax(alive)) if survivors else None
        best = int(np.argmax(scores)) if survivors else 0
        info = {
            "candidates": len(params),
            "survivors": survivors,
            "candidate_T_P": [float(v) if math.isfinite(v) else None for v in t_p],
            "candidate_s": [float(v) if math.isfinite(v) else None for v in scores],
            "B_query": b_query,
            "chosen": best if survivors else None,
            "most_probable_survivor": first,
            "filter_changed": bool(survivors and first != 0),
            "sp_changed": bool(survivors and best != first),
        }
        if survivors == 0 and observation.params is not None:
            return Plan(
                observation.params, formulation=self.formulation, info={**info, "kept": True}
            )
        return Plan(
            params[best],
            formulation=self.formulation,
            T_P=float(t_p[best]) if math.isfinite(t_p[best]) else None,
            info={**info, "kept": False},
        )


def make_kent2021(
    filter: bool = False, formulation: str = "legacy", **options: Any
) -> InferenceController:
    """The Kent et al. [7] controller: legacy CPG, MAP, no filter. ``filter = True``
    (with ``top_k`` > 1) and ``formulation = "proposed"`` add the paper's mechanisms to
    it one at a time (configs/ablation.toml)."""
    options = {"top_k": 4 if filter else 1, **options}
    return InferenceController("kent2021", formulation, use_filter=filter, **options)


def make_proposed(
    filter: bool = True, formulation: str = "proposed", **options: Any
) -> InferenceController:
    """The paper's controller: proposed CPG, top-k candidates filtered and scored by s(P).
    ``filter = False`` executes the most probable candidate (no s(P)); ``formulation =
    "legacy"`` runs it on the legacy CPG (an ablation, with a graph fitted to the legacy
    mapping)."""
    return InferenceController("proposed", formulation, use_filter=filter, **options)
