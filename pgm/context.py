"""Context inputs: continuous values given as a point or as weighted particles.

A context holds, for each context name, ``P`` particle values (shape ``(P,)``) and one
weight vector (shape ``(P,)``, normalised to sum 1). A point value is one particle of
weight 1. Units are whatever the graph's factors were trained on (for the gait presets:
E in m, B in 1/m).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pgm.errors import SpecError

__all__ = ["Context", "as_context"]


@dataclass(frozen=True, eq=False)
class Context:
    """Weighted particles over the context inputs.

    | field   | shape        | meaning                                  |
    |---------|--------------|------------------------------------------|
    | values  | name → (P,)  | particle values of each context input    |
    | weights | (P,)         | particle weights, non-negative, sum 1    |
    """

    values: Mapping[str, np.ndarray]
    weights: np.ndarray

    @staticmethod
    def point(values: Mapping[str, float]) -> Context:
        """One particle of weight 1: ``Context.point({"E": 0.02, "B": 0.5})``."""
        return Context.particles({k: [v] for k, v in values.items()})

    @staticmethod
    def particles(
        values: Mapping[str, Sequence[float]], weights: Sequence[float] | None = None
    ) -> Context:
        """``P`` weighted particles; ``weights`` default to uniform and are normalised."""
        arrays: dict[str, np.ndarray] = {}
        length = None
        for name, vals in values.items():
            try:
                arr = np.asarray(vals, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise SpecError(f"context {name!r}: values must be numbers ({exc})") from None
            if arr.size == 0:
                raise SpecError(f"context {name!r}: no particle values")
            if not np.all(np.isfinite(arr)):
                raise SpecError(f"context {name!r}: values must be finite, got {arr.tolist()}")
            if length is not None and arr.size != length:
                raise SpecError(
                    f"context {name!r}: {arr.size} particles, other inputs have {length}"
                )
            length = arr.size
            arrays[name] = arr
        if length is None:
            length = 1
        if weights is None:
            w = np.full(length, 1.0 / length)
        else:
            w = np.asarray(weights, dtype=np.float64).reshape(-1)
            if w.size != length:
                raise SpecError(f"context weights: {w.size} weights for {length} particles")
            if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
                raise SpecError("context weights: must be finite, non-negative and not all zero")
            w = w / w.sum()
        return Context(values=arrays, weights=w)

    @property
    def num_particles(self) -> int:
        """``P``, the number of particles."""
        return int(self.weights.size)

    def matrix(self, names: Sequence[str]) -> np.ndarray:
        """Particle values of ``names`` as an array of shape ``(P, len(names))``."""
        missing = [n for n in names if n not in self.values]
        if missing:
            raise SpecError(f"context: missing value for {missing} (needs {list(names)})")
        if not names:
            return np.zeros((self.num_particles, 0))
        return np.stack([self.values[n] for n in names], axis=1)


def as_context(context: Context | Mapping[str, float] | None) -> Context:
    """Accept a :class:`Context`, a mapping name → point value, or ``None`` (no inputs)."""
    if context is None:
        return Context.point({})
    if isinstance(context, Context):
        return context
    if isinstance(context, Mapping):
        return Context.point(context)
    raise SpecError(f"context must be a Context or a mapping name -> value, got {context!r}")
