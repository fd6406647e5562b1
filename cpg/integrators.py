"""The registry of T_P integrators, by the name ``convergence_times(backend=...)`` takes.

``numpy`` (float64 reference, both formulations, :mod:`cpg.stability`), ``numba``
(float32 SIMD kernel over candidates, proposed only, :mod:`cpg.fast`) and ``numba64``
(float64 compiled, one candidate at a time, both formulations, :mod:`cpg.stepper`).
Each is ``(z (N, 6, 2), batch, formulation, config) -> (N,)`` T_P in s. The registry
imports the integrators and none of them imports it or :mod:`cpg.convergence`.
Not the pgm inference registry ``pgm.BACKENDS``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np

from cpg.fast import fast_convergence_times
from cpg.stability import numpy_convergence_times
from cpg.stepper import compiled_convergence_times

__all__ = ["CONVERGENCE_INTEGRATORS"]

CONVERGENCE_INTEGRATORS: Mapping[str, Callable[..., np.ndarray]] = MappingProxyType(
    {
        "numpy": numpy_convergence_times,
        "numba": fast_convergence_times,
        "numba64": compiled_convergence_times,
    }
)
