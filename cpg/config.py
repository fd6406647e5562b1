"""Numerical settings of the CPG (the choices the paper leaves open; see docs/cpg.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["CPGConfig", "FORMULATIONS", "check_formulation"]

#: The two CPG formulations: the paper's Eq. 4-5 and our reconstruction of Kent et al. [7].
FORMULATIONS: tuple[str, ...] = ("proposed", "legacy")


def check_formulation(formulation: str) -> str:
    """Return ``formulation`` if it is one of FORMULATIONS, else raise ValueError."""
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
    return formulation


@dataclass(frozen=True)
class CPGConfig:
    """Settings shared by every oscillator.

    ===================  ======  ===================================================
    field                unit    meaning
    ===================  ======  ===================================================
    ``period_s``         s       step period shared by all oscillators on their cycles
    ``dt_s``             s       integrator step (midpoint RK2); 1/240 = the sim rate
    ``gamma``            1/s     rate of convergence to the limit cycle (radial)
    ``coupling_gain``    1/rad   c in M(delta) = exp(c * delta)
    ``legacy_coupling``  1/s     lambda of the legacy penalty coupling
    ``eps_h``            --      stable state: |1 - H_i| <= eps_h for every leg
    ``eps_theta``        rad     stable state: |wrap(theta_i - theta_1 - k_i)| <= eps_theta
    ``horizon_s``        s       candidates not stable within it are filtered out
    ``dwell_s``          s       the stable state must hold from T_P for this long
                                 (0 = the literal "first time it holds")
    ===================  ======  ===================================================
    """

    period_s: float = 1.0
    dt_s: float = 1.0 / 240.0
    gamma: float = 10.0
    coupling_gain: float = 1.0
    legacy_coupling: float = 2.0
    eps_h: float = 0.05
    eps_theta: float = 0.1
    horizon_s: float = 2.0
    dwell_s: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{f.name} must be a real number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value!r}")
            if f.name in ("legacy_coupling", "horizon_s", "dwell_s"):
                if value < 0.0:
                    raise ValueError(f"{f.name} must be >= 0, got {value!r}")
            elif value <= 0.0:
                raise ValueError(f"{f.name} must be > 0, got {value!r}")
            object.__setattr__(self, f.name, value)
        if self.dt_s > self.period_s:
            raise ValueError(f"dt_s must be <= period_s ({self.period_s:g} s), got {self.dt_s!r}")
