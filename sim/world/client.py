"""Physics settings and the one PyBullet DIRECT client per process (SPEC §6).

=======================  =============================================  ========
field                    meaning                                        default
=======================  =============================================  ========
time_step_s              physics step                                   1/240 s
solver_iterations        constraint solver iterations per step          10
gravity_m_s2             gravity along -z                               9.81
=======================  =============================================  ========

With these settings a standing 20 kg robot sinks 0.1 mm into the ground and feet on
obstacles stay within 5 mm (measured in ``tests/sim/world/test_client.py``; see docs/sim.md).
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass

__all__ = ["SimSettings", "make_client"]


@dataclass(frozen=True)
class SimSettings:
    """Physics engine settings of an episode (see the module table)."""

    time_step_s: float = 1.0 / 240.0
    solver_iterations: int = 10
    gravity_m_s2: float = 9.81

    def __post_init__(self) -> None:
        if not 0 < self.time_step_s <= 0.05:
            raise ValueError("SimSettings.time_step_s must be in (0, 0.05] s")
        if not 1 <= int(self.solver_iterations) <= 1000:
            raise ValueError("SimSettings.solver_iterations must be in [1, 1000]")


@contextlib.contextmanager
def _quiet_stdout():
    """PyBullet's C code prints to file descriptor 1 on connect; keep stdout clean
    (the CLI's --json output lives there)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def make_client(settings: SimSettings = SimSettings()):
    """A new headless PyBullet client (``BulletClient(DIRECT)``) configured by ``settings``."""
    with _quiet_stdout():
        import pybullet
        from pybullet_utils.bullet_client import BulletClient

        client = BulletClient(connection_mode=pybullet.DIRECT)
    client.setGravity(0.0, 0.0, -settings.gravity_m_s2)
    client.setTimeStep(settings.time_step_s)
    client.setPhysicsEngineParameter(
        numSolverIterations=int(settings.solver_iterations), deterministicOverlappingPairs=1
    )
    return client
