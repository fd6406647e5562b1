"""The stateful six-oscillator CPG that drives one hexapod in the simulator's loop."""

from __future__ import annotations

import math

import numpy as np

from cpg.config import CPGConfig, check_formulation
from cpg.dynamics import OscillatorBatch, broadcast_state
from cpg.geometry import phase, point_at_uniform_phase
from cpg.params import GaitParams
from cpg.stability import stable_mask
from cpg.stepper import advance_network

__all__ = ["CPG", "CPGDivergenceError"]


class CPGDivergenceError(FloatingPointError):
    """The oscillator state became non-finite or blew up."""


class CPG:
    """Six coupled super-elliptical oscillators (legs 1..6) under one parameter set.

    ===============  ==================================================================
    argument         meaning
    ===============  ==================================================================
    ``params``       GaitParams
    ``formulation``  "proposed" (Eq. 4-5) or "legacy" (penalty coupling)
    ``config``       CPGConfig (period, step, gains, tolerances)
    ``state``        (6, 2) initial (x, y) per oscillator in m; None = on the limit
                     cycles at the gait's uniform phases psi_i = k_i
    ===============  ==================================================================
    """

    def __init__(
        self,
        params: GaitParams,
        formulation: str = "proposed",
        config: CPGConfig = CPGConfig(),  # noqa: B008 - frozen dataclass, immutable default
        state: np.ndarray | None = None,
    ) -> None:
        if not isinstance(params, GaitParams):
            raise ValueError(f"params must be a GaitParams, got {type(params).__name__}")
        if not isinstance(config, CPGConfig):
            raise ValueError(f"config must be a CPGConfig, got {type(config).__name__}")
        self.formulation = check_formulation(formulation)
        self.config = config
        self._set_batch(params)
        if state is None:
            state = point_at_uniform_phase(
                self.params.offsets, self._batch.a[0], self._batch.b[0], params.d
            )
        self.state = state
        self.time_s = 0.0

    def _set_batch(self, params: GaitParams) -> None:
        self._params = params
        self._batch = OscillatorBatch.from_params(params, self.config)

    @property
    def params(self) -> GaitParams:
        return self._params

    @property
    def state(self) -> np.ndarray:
        """(6, 2) current (x, y) per oscillator, m (a copy)."""
        return self._state.copy()

    @state.setter
    def state(self, value: np.ndarray) -> None:
        z = np.asarray(value, dtype=np.float64)
        if z.shape != (6, 2):
            raise ValueError(f"state must have shape (6, 2), got shape {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError("state must be finite")
        self._state = z.copy()

    def advance(self, duration_s: float) -> np.ndarray:
        """Integrate for ``duration_s`` s (sub-steps <= config.dt_s); returns the new state.

        Runs the compiled float64 stepper of :mod:`cpg.stepper` (the same arithmetic as
        :func:`cpg.dynamics.integrate`, without its per-call Python overhead).

        Raises CPGDivergenceError if the state becomes non-finite (never for the
        default settings from a finite state; see docs/cpg.md).
        """
        duration_s = float(duration_s)
        if not math.isfinite(duration_s) or duration_s < 0.0:
            raise ValueError(f"duration_s must be a finite number >= 0 s, got {duration_s!r}")
        z = advance_network(self._state, self._batch, self.formulation, self.config, duration_s)
        if not np.all(np.isfinite(z)):
            raise CPGDivergenceError(
                f"CPG state diverged within {duration_s!r} s under {self._params!r}"
            )
        self._state = z
        self.time_s += duration_s
        return self.state

    def set_params(self, params: GaitParams) -> None:
        """Switch to new parameters; the state is kept and converges to the new cycles."""
        if not isinstance(params, GaitParams):
            raise ValueError(f"params must be a GaitParams, got {type(params).__name__}")
        self._set_batch(params)

    def phases(self) -> np.ndarray:
        """(6,) theta_i in [0, 2 pi) rad (Eq. 2-3)."""
        b = self._batch
        return phase(self._state[None], b.a, b.b, b.d)[0]

    def uniform_phases(self) -> np.ndarray:
        """(6,) uniform phases psi_i in [0, 2 pi) rad, those the coupling and the stable
        test use (= phases() for d = 2)."""
        return self._batch.phases(self._state[None])[0]

    def is_stable(self) -> bool:
        """The stable-state test (config.eps_h, config.eps_theta) at the current state."""
        return bool(stable_mask(broadcast_state(self._state, 1), self._batch, self.config)[0])

    def __repr__(self) -> str:
        return f"CPG({self._params!r}, formulation={self.formulation!r}, t={self.time_s:.3f} s)"
