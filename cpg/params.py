"""The ten gait parameters P of the hexapod CPG (SPEC §3), their domains and the mirror.

=========  =====  ==========================================================
name       unit   meaning
=========  =====  ==========================================================
``d``      --     super-ellipse exponent (2 = ellipse, 8 = rectangle-like)
``k2..k6`` rad    desired phase lead of leg i over leg 1 (``k1 = 0``)
``a1``     m      semi-major axis (half step length) of the left legs 1-3
``a2``     m      semi-major axis of the right legs 4-6
``b``      m      semi-minor axis (step height) of all legs
``h``      m      body height
=========  =====  ==========================================================

Legs are numbered 1 LF, 2 LM, 3 LR, 4 RR, 5 RM, 6 RF (counter-clockwise from above).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from types import MappingProxyType

import numpy as np

__all__ = [
    "DEFAULT_DOMAINS",
    "GAIT_OFFSETS",
    "GaitParams",
    "PARAM_NAMES",
    "mirror",
    "validate_param_array",
    "wrap_offset",
]

TWO_PI = 2.0 * math.pi

PARAM_NAMES: tuple[str, ...] = ("d", "k2", "k3", "k4", "k5", "k6", "a1", "a2", "b", "h")
_OFFSET_NAMES = ("k2", "k3", "k4", "k5", "k6")

_THIRDS = tuple(i * math.pi / 3.0 for i in range(6))

#: Default discrete domains of SPEC §3 (the one place they are written down).
DEFAULT_DOMAINS: Mapping[str, tuple[float, ...]] = MappingProxyType(
    {
        "d": (2.0, 8.0),
        **{name: _THIRDS for name in _OFFSET_NAMES},
        "a1": (0.05, 0.075, 0.10, 0.125, 0.15),
        "a2": (0.05, 0.075, 0.10, 0.125, 0.15),
        "b": (0.05, 0.10, 0.15, 0.20),
        "h": (0.12, 0.16, 0.20, 0.24),
    }
)

_PI = math.pi
#: Offsets (k2, ..., k6) in rad of the three classic hexapod gaits (see docs/cpg.md).
#: tripod: {1, 3, 5} against {2, 4, 6}; wave: one leg at a time, back to front on the
#: left side, then back to front on the right; ripple: a back-to-front wave on each side
#: (thirds of a period), the right side half a period behind the left.
GAIT_OFFSETS: Mapping[str, tuple[float, ...]] = MappingProxyType(
    {
        "tripod": (_PI, 0.0, _PI, 0.0, _PI),
        "wave": (_PI / 3, 2 * _PI / 3, 5 * _PI / 3, 4 * _PI / 3, _PI),
        "ripple": (2 * _PI / 3, 4 * _PI / 3, _PI / 3, 5 * _PI / 3, _PI),
    }
)

# (field, lower bound, bound is inclusive, unit) for the validated fields.
_BOUNDS: dict[str, tuple[float, bool, str]] = {
    "d": (1.0, True, ""),
    "a1": (0.0, False, " m"),
    "a2": (0.0, False, " m"),
    "b": (0.0, False, " m"),
    "h": (0.0, False, " m"),
}


def wrap_offset(value: float) -> float:
    """Wrap an angle in rad to [0, 2*pi)."""
    wrapped = math.fmod(value, TWO_PI)
    if wrapped < 0.0:
        wrapped += TWO_PI
    if wrapped >= TWO_PI:  # -tiny + 2*pi rounds up to 2*pi
        wrapped = 0.0
    return wrapped


def _check_field(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if name in _BOUNDS:
        lower, inclusive, unit = _BOUNDS[name]
        ok = value >= lower if inclusive else value > lower
        if not ok:
            rel = ">=" if inclusive else ">"
            raise ValueError(f"{name} must be {rel} {lower:g}{unit}, got {value!r}")
    return value


@dataclass(frozen=True)
class GaitParams:
    """One set of the ten CPG parameters (units in the module docstring).

    Validated on construction: ``a1, a2, b, h > 0``, ``d >= 1``, all finite; the
    offsets ``k2..k6`` are wrapped to [0, 2*pi). A bad field raises ``ValueError``
    naming it and its allowed range.
    """

    d: float
    k2: float
    k3: float
    k4: float
    k5: float
    k6: float
    a1: float
    a2: float
    b: float
    h: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = _check_field(f.name, getattr(self, f.name))
            if f.name in _OFFSET_NAMES:
                value = wrap_offset(value)
            object.__setattr__(self, f.name, value)

    @classmethod
    def from_assignment(cls, assignment: Mapping[str, float]) -> GaitParams:
        """Build from a name -> value mapping holding exactly the names of PARAM_NAMES."""
        if not isinstance(assignment, Mapping):
            raise ValueError(f"assignment must be a mapping of {PARAM_NAMES}, got {assignment!r}")
        missing = [n for n in PARAM_NAMES if n not in assignment]
        extra = sorted(str(n) for n in assignment if n not in PARAM_NAMES)
        if missing:
            raise ValueError(f"assignment is missing parameter(s) {missing}")
        if extra:
            raise ValueError(f"assignment has unknown parameter(s) {extra}; known: {PARAM_NAMES}")
        return cls(**{n: assignment[n] for n in PARAM_NAMES})

    def as_assignment(self) -> dict[str, float]:
        """The parameters as a name -> value dict (rad, m)."""
        return {n: getattr(self, n) for n in PARAM_NAMES}

    def to_array(self) -> np.ndarray:
        """(10,) float64 in PARAM_NAMES order."""
        return np.array([getattr(self, n) for n in PARAM_NAMES], dtype=np.float64)

    @classmethod
    def from_array(cls, values: Sequence[float] | np.ndarray) -> GaitParams:
        """Inverse of :meth:`to_array`; ``values`` has 10 entries in PARAM_NAMES order."""
        arr = np.asarray(values)
        if arr.shape != (len(PARAM_NAMES),):
            raise ValueError(
                f"values must have shape ({len(PARAM_NAMES)},) in order {PARAM_NAMES}, "
                f"got shape {arr.shape}"
            )
        return cls(**{n: arr[i].item() for i, n in enumerate(PARAM_NAMES)})

    @classmethod
    def for_gait(
        cls,
        gait: str = "tripod",
        *,
        d: float = 2.0,
        a1: float = 0.1,
        a2: float = 0.1,
        b: float = 0.1,
        h: float = 0.2,
    ) -> GaitParams:
        """Parameters of a named gait of GAIT_OFFSETS with the given shape (m)."""
        if gait not in GAIT_OFFSETS:
            raise ValueError(f"gait must be one of {sorted(GAIT_OFFSETS)}, got {gait!r}")
        k = GAIT_OFFSETS[gait]
        return cls(d, k[0], k[1], k[2], k[3], k[4], a1, a2, b, h)

    @property
    def offsets(self) -> np.ndarray:
        """(6,) phase offsets [0, k2..k6] in rad, leg order 1..6."""
        return np.array([0.0, self.k2, self.k3, self.k4, self.k5, self.k6])

    @property
    def step_lengths(self) -> np.ndarray:
        """(6,) semi-major axis per leg in m: a1 for legs 1-3, a2 for legs 4-6."""
        return np.array([self.a1] * 3 + [self.a2] * 3)

    def mirrored(self) -> GaitParams:
        """The left/right mirror (see :func:`mirror`)."""
        return mirror(self)


def _snap_to_sixths(angle: float) -> float:
    # Offsets on the default grid (multiples of pi/3) stay exactly on it after the
    # subtraction, so a mirrored domain value is a domain value (and mirror an exact
    # involution there); elsewhere the rounding error is below 1e-15 rad anyway.
    nearest = round(angle / (math.pi / 3.0))
    if abs(angle - nearest * math.pi / 3.0) < 1e-9:
        return _THIRDS[nearest % 6]
    return angle


def mirror(params: GaitParams) -> GaitParams:
    """Left/right mirror of a parameter set (SPEC §3); an involution.

    Swaps a1 and a2 and the legs 1<->6, 2<->5, 3<->4: the mirrored leg i runs with the
    phase of leg 7-i, re-referenced to the new leg 1: ``k'_i = k_{7-i} - k_6``.
    """
    k = params.offsets
    mirrored_k = [_snap_to_sixths(wrap_offset(k[5 - i] - k[5])) for i in range(6)]
    return GaitParams(
        params.d,
        *mirrored_k[1:],
        a1=params.a2,
        a2=params.a1,
        b=params.b,
        h=params.h,
    )


def validate_param_array(values: object, name: str = "candidates") -> np.ndarray:
    """Check an (N, 10) array of parameter sets; return it as float64 with wrapped offsets.

    Raises ``ValueError`` naming the first bad field (and its row) otherwise.
    """
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be an (N, {len(PARAM_NAMES)}) array of numbers in order "
            f"{PARAM_NAMES} or a sequence of GaitParams"
        ) from None
    if arr.size == 0:
        arr = arr.reshape(0, len(PARAM_NAMES))
    if arr.ndim != 2 or arr.shape[1] != len(PARAM_NAMES):
        raise ValueError(
            f"{name} must have shape (N, {len(PARAM_NAMES)}) in order {PARAM_NAMES}, "
            f"got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    for col, field_name in enumerate(PARAM_NAMES):
        if field_name in _BOUNDS:
            lower, inclusive, _ = _BOUNDS[field_name]
            with np.errstate(invalid="ignore"):
                bad[:, col] |= arr[:, col] < lower if inclusive else arr[:, col] <= lower
    if bad.any():
        row, col = np.argwhere(bad)[0]
        try:
            _check_field(PARAM_NAMES[col], arr[row, col])
        except ValueError as exc:
            raise ValueError(f"{name}[{row}]: {exc}") from None
    arr = arr.copy()
    offsets = np.mod(arr[:, 1:6], TWO_PI)
    offsets[offsets >= TWO_PI] = 0.0
    arr[:, 1:6] = offsets
    return arr
