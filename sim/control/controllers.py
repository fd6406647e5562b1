"""Path-following controllers: the interface, a registry by name, ``baseline`` and ``fixed``.

The protocol (:class:`Controller`): ``reset(seed)`` at the start of every episode, then
``act(observation) -> Plan`` at t = 0 and every replan period (default 1 s) of the env
(:mod:`sim.episodes.env`, :func:`sim.episodes.rollout.run_episode`). The observation
carries the time, the base pose, E (perception, m), B (pure pursuit curvature, 1/m), the
running CPG's state, parameters and formulation. A :class:`Plan` holds the parameters,
optionally a CPG formulation switch and the convergence time T_P the controller
predicted, and an ``info`` mapping of the controller's own diagnostics, which the env
records in every replan as they are (JSON-converted). A controller's ``formulation``
attribute is the formulation the episode starts with. ``baseline``, ``fixed``,
``kent2021``, ``proposed`` and a user's own class are peers: anything with these three
members runs.

Controllers are looked up by name in :data:`CONTROLLERS`, a table of
``name -> "module:factory"``; a factory takes the controller's options (a mapping) and
returns the controller; a new built-in controller is one line there (a broken entry
raises when the controller is made).

``baseline`` (SPEC §6.7, the paper's hand-tuned controller): alternating tripod,
ellipse (d = 2), b = h = 0.2 m and

    a1 = 0.15 beta + 0.05,  a2 = 0.15 (1 - beta) + 0.05,  both clamped to [0.05, 0.15],
    beta = clip(0.5 - 0.5 * kappa / kappa_full, 0, 1)

where kappa is the pure-pursuit curvature (1/m, > 0 = left) and ``kappa_full`` the
curvature the robot walks with at the extreme setting a1 = 0.05, a2 = 0.15 (measured on
our robot with b = h = 0.2 m: 0.53 1/m; see docs/sim.md). So kappa = 0 gives beta = 0.5
(a1 = a2 = 0.125 m, straight), kappa >= kappa_full gives beta = 0 (a1 = 0.05, a2 = 0.15:
full left) and kappa <= -kappa_full gives beta = 1 (full right); in between the step
difference a2 - a1 = 0.3 (0.5 - beta) is proportional to kappa.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from cpg import GaitParams
from sim.control.curvature_feedback import CurvatureFeedback, CurvatureFeedbackConfig

__all__ = [
    "CONTROLLERS",
    "BaselineController",
    "Controller",
    "FixedController",
    "Observation",
    "Plan",
    "baseline_steering",
    "controller_names",
    "make_controller",
]


@dataclass(frozen=True)
class Observation:
    """What a controller sees at a replan.

    ============  ==================================================  =========
    field         meaning                                             unit
    ============  ==================================================  =========
    t             time since the episode started                      s
    pose          base (x, y, yaw) in the world frame                 m, m, rad
    E             perception's average obstacle height                m
    B             pure-pursuit curvature, > 0 = left                  1/m
    cpg_state     (6, 2) oscillator state, None before the CPG runs   m
    params        parameters executing now, None at t = 0             --
    formulation   formulation of the running CPG                      --
    cpg_config    the env's :class:`cpg.CPGConfig` (convergence       --
                  horizon, coupling); None = the defaults
    ============  ==================================================  =========
    """

    t: float
    pose: tuple[float, float, float]
    E: float
    B: float
    cpg_state: np.ndarray | None
    params: Any | None
    formulation: str
    cpg_config: Any = None


@dataclass(frozen=True)
class Plan:
    """A controller's decision.

    ===========  ================================================================
    field        meaning
    ===========  ================================================================
    params       :class:`cpg.GaitParams` to execute
    formulation  CPG formulation to run them on (None = keep the running one)
    T_P          convergence time the controller predicted, s (None = the env
                 simulates it for the record)
    info         the controller's diagnostics (recorded in each replan)
    ===========  ================================================================
    """

    params: GaitParams
    formulation: str | None = None
    T_P: float | None = None
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.params, GaitParams):
            raise ValueError(f"Plan.params: expected a cpg.GaitParams, got {self.params!r}")


class Controller(Protocol):
    """What the env's episodes run (see the module doc)."""

    name: str
    formulation: str

    def reset(self, seed: int) -> None: ...

    def act(self, observation: Observation) -> Plan: ...


def baseline_steering(curvature: float, full_turn_curvature: float) -> float:
    """beta in [0, 1] from the pure-pursuit curvature (module docstring); 0.5 = straight."""
    if not math.isfinite(curvature):
        return 0.5
    return float(np.clip(0.5 - 0.5 * curvature / full_turn_curvature, 0.0, 1.0))


class BaselineController:
    """SPEC §6.7 baseline; options: ``full_turn_curvature`` (1/m), ``b``, ``h``, ``d`` (m)
    and ``curvature_gain`` (our curvature feedback on B, :mod:`sim.control.curvature_feedback`;
    0 = off, the paper's loop; a variant reported for every controller)."""

    name = "baseline"
    formulation = "proposed"

    def __init__(
        self,
        full_turn_curvature: float = 0.53,
        b: float = 0.2,
        h: float = 0.2,
        d: float = 2.0,
        curvature_gain: float = 0.0,
    ) -> None:
        if not full_turn_curvature > 0:
            raise ValueError("baseline: full_turn_curvature must be > 0 (1/m)")
        self.full_turn_curvature = float(full_turn_curvature)
        self.b, self.h, self.d = float(b), float(h), float(d)
        self._feedback_config = CurvatureFeedbackConfig(gain=curvature_gain)
        self.feedback = CurvatureFeedback(self._feedback_config)

    def step_lengths(self, curvature: float) -> tuple[float, float]:
        beta = baseline_steering(curvature, self.full_turn_curvature)
        a1 = min(max(0.15 * beta + 0.05, 0.05), 0.15)
        a2 = min(max(0.15 * (1.0 - beta) + 0.05, 0.05), 0.15)
        return a1, a2

    def reset(self, seed: int) -> None:
        """A new episode: the curvature feedback (if on) forgets the last one."""
        self.feedback = CurvatureFeedback(self._feedback_config)

    def act(self, observation: Observation) -> Plan:
        b_query = observation.B
        if math.isfinite(b_query) and self._feedback_config.gain > 0:
            b_query = self.feedback.query(observation.pose, b_query)
        a1, a2 = self.step_lengths(b_query)
        params = GaitParams.for_gait("tripod", d=self.d, a1=a1, a2=a2, b=self.b, h=self.h)
        info = {"B_query": b_query} if self._feedback_config.gain > 0 else {}
        return Plan(params, formulation=self.formulation, info=info)


class FixedController:
    """Executes the same parameters at every replan; options: ``params`` (a mapping of the
    ten parameters, or GaitParams) and ``formulation``."""

    name = "fixed"

    def __init__(self, params: Any = None, formulation: str = "proposed") -> None:
        from cpg import FORMULATIONS

        if params is None:
            raise ValueError("fixed controller: option 'params' is required")
        if not isinstance(params, GaitParams):
            params = GaitParams.from_assignment(dict(params))
        if formulation not in FORMULATIONS:
            raise ValueError(f"fixed controller: formulation must be one of {FORMULATIONS}")
        self.params = params
        self.formulation = formulation

    def reset(self, seed: int) -> None:
        """Nothing to reset."""

    def act(self, observation: Observation) -> Plan:
        return Plan(self.params, formulation=self.formulation)


#: name -> "module:factory", resolved when the controller is made (the inference
#: controllers load torch and their trained graph only then; ``baseline`` needs neither).
CONTROLLERS: Mapping[str, str] = MappingProxyType(
    {
        "baseline": "sim.control.controllers:BaselineController",
        "fixed": "sim.control.controllers:FixedController",
        "kent2021": "sim.control.inference_controllers:make_kent2021",
        "proposed": "sim.control.inference_controllers:make_proposed",
    }
)


def _resolve(name: str):
    # a broken entry is our bug: it raises (ImportError, AttributeError), never hides
    module_name, attr = CONTROLLERS[name].split(":")
    return getattr(importlib.import_module(module_name), attr)


def controller_names() -> tuple[str, ...]:
    """Names of the registered controllers."""
    return tuple(CONTROLLERS)


def make_controller(name: str, options: Mapping[str, Any] | None = None) -> Controller:
    """The controller ``name`` built with ``options``; ValueError for an unknown name."""
    if name not in CONTROLLERS:
        raise ValueError(
            f"controller: unknown name {name!r}; known: {', '.join(controller_names())}"
        )
    return _resolve(name)(**dict(options or {}))
