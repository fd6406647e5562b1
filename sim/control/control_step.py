"""The per-physics-step control as one compiled call: CPG advance -> foot targets -> IK
-> joint offsets (encoder drift), for :class:`sim.control.gait.GaitDriver`.

``CPG.advance`` and ``LegKinematics.oscillators_to_joints`` each pay a few microseconds
of Python argument handling per call, which at 240 Hz is a measurable share of a
physics step (benchmarks/bench_sim.py). :class:`ControlKernel` packs the arguments of
both compiled kernels once per parameter set and calls them in one numba function,
advancing the CPG's state array in place. It is the same arithmetic as
``CPG.advance(dt)`` followed by ``oscillators_to_joints`` (tests/sim/control/test_gait.py checks
equality to the last bit).
"""

from __future__ import annotations

import math

import numba
import numpy as np

# the compiled kernels behind CPG.advance and LegKinematics.oscillators_to_joints; called
# here from compiled code, which cannot go through their Python wrappers
from cpg.dynamics import DIVERGENCE_LIMIT, TIE_BREAK_RAD
from cpg.stepper import _advance, phase_tables
from sim.world.kinematics import _oscillators_to_joints

__all__ = ["ControlKernel"]


# the layout of the packed argument buffer (float64): a, b, k per leg (3 x 6), the
# scalars d, omega, gamma, gain_c, lam, dt, limit, tie, h, coxa, l1, l2, foot_r (13),
# steps, legacy, table length (3), the robot table (6 x 6: nominal xy, mount xy, cos, sin
# of the mount yaw), then the psi and the polar table (table length each)
_SCALARS = 18
_COUNTS = _SCALARS + 13
_ROBOT = _COUNTS + 3
_TABLES = _ROBOT + 36


@numba.njit(cache=True, nogil=True)
def _control(z, packed, offsets, out):  # pragma: no cover - compiled
    # one buffer instead of seven arrays: numba's dispatcher checks every argument's type
    # on each call, ~0.1 us per array (measured in docs/env.md, "Speed")
    s = packed[_SCALARS:_COUNTS]
    steps, legacy, n = int(packed[_COUNTS]), packed[_COUNTS + 1] != 0.0, int(packed[_COUNTS + 2])
    robot = packed[_ROBOT:_TABLES].reshape((6, 6))
    psi, polar = packed[_TABLES : _TABLES + n], packed[_TABLES + n : _TABLES + 2 * n]
    if steps > 0 and not _advance(
        z, packed[0:6], packed[6:12], s[0], packed[12:18], s[1], legacy, s[2], s[3], s[4],
        s[5], steps, s[6], s[7], psi, polar,
    ):  # fmt: skip
        return False
    _oscillators_to_joints(
        z, robot[:, 0:2], s[8], robot[:, 2:4], robot[:, 4], robot[:, 5], s[9], s[10], s[11],
        s[12], out,
    )  # fmt: skip
    for i in range(18):
        out[i] += offsets[i]
    return True


class ControlKernel:
    """One driver's compiled control step; :meth:`bind` again after the CPG changes."""

    def __init__(self, kinematics, time_step_s: float) -> None:
        k = kinematics
        self._robot = np.column_stack([k._nominal, k._mount, k._cos, k._sin]).astype(np.float64)
        self._geometry = (float(k._coxa), float(k._l1), float(k._l2), float(k._r))
        self.time_step_s = float(time_step_s)
        self._cpg = None
        self._params = None
        self._packed = np.empty(0)

    def bind(self, cpg) -> None:
        """Pack the arguments for ``cpg`` (a :class:`cpg.CPG`) under its current params."""
        batch, config = cpg._batch, cpg.config
        steps = math.ceil(self.time_step_s / config.dt_s - 1e-9)
        psi, polar, _ = phase_tables(batch.d[:1, 0])
        if psi.shape != polar.shape:
            raise ValueError("ControlKernel: the psi and polar tables must be of one length")
        scalars = [
            float(batch.d[0, 0]), float(batch.omega[0, 0]), config.gamma, config.coupling_gain,
            config.legacy_coupling, self.time_step_s / steps if steps else 0.0,
            DIVERGENCE_LIMIT, TIE_BREAK_RAD, float(cpg.params.h), *self._geometry,
        ]  # fmt: skip
        counts = [steps, 1.0 if cpg.formulation == "legacy" else 0.0, psi.shape[1]]
        self._packed = np.concatenate(
            [batch.a[0], batch.b[0], batch.k[0], scalars, counts, self._robot.ravel(),
             psi[0], polar[0]],
        ).astype(np.float64)  # fmt: skip
        self._cpg, self._params = cpg, cpg.params

    def bound(self, cpg):
        """(compiled step, packed arguments) for ``cpg``: ``step(z, packed, offsets, out)``
        advances the (6, 2) state z in place, writes the (18,) targets (rad) into out and
        returns False if the CPG diverged; :meth:`step` with the bookkeeping left out (the
        caller keeps ``cpg.time_s``; :meth:`sim.control.gait.GaitDriver.run` does)."""
        if cpg is not self._cpg or cpg.params is not self._params:
            self.bind(cpg)
        return _control, self._packed

    def step(self, cpg, offsets: np.ndarray, out: np.ndarray) -> bool:
        """Advance ``cpg`` by one control period in place and write the (18,) joint
        targets (rad) into ``out``; False if the CPG diverged (its state is then NaN)."""
        control, packed = self.bound(cpg)
        z = cpg._state  # advanced in place: the CPG object stays the one source of its state
        ok = control(z, packed, offsets, out)
        if not ok:
            z[:] = np.nan
        cpg.time_s += self.time_step_s
        return ok
