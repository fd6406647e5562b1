"""The data that the learners read: one row per sample, one column per variable.

``data`` is either

- an array ``(N, n)`` of **value indices** (``graph.variables[j].values[data[i, j]]`` is
  sample ``i``'s value of variable ``j``), columns in the graph's variable order: an
  integer array with ``-1`` for a missing value, or a float array with ``NaN``;
- or a mapping name → 1-D array of value indices (same conventions); a variable the
  mapping leaves out is hidden (missing in every row).

:func:`as_matrix` checks either form and returns the integer matrix (``-1``: missing).
No pandas is needed; ``pandas.DataFrame.to_numpy()`` of index columns fits.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pgm.errors import SpecError
from pgm.factors import TabularFactor
from pgm.graph import FactorGraph

__all__ = ["MISSING", "as_matrix", "check_tables_only"]

MISSING = -1
"""The missing-value code of the integer data matrix."""


def _column(name: str, values: object, size: int, rows: int | None) -> np.ndarray:
    col = np.asarray(values)
    if col.ndim != 1:
        raise SpecError(f"data column {name!r}: expected a 1-D array, got shape {list(col.shape)}")
    if rows is not None and col.shape[0] != rows:
        raise SpecError(f"data column {name!r}: {col.shape[0]} rows, the others have {rows}")
    if col.dtype.kind == "f":
        missing = np.isnan(col)
        whole = np.where(missing, 0.0, col)
        if (whole != np.round(whole)).any():
            raise SpecError(f"data column {name!r}: value indices must be whole numbers")
        out = np.where(missing, MISSING, whole).astype(np.intp)
    elif col.dtype.kind in "iub":
        out = col.astype(np.intp)
    else:
        raise SpecError(
            f"data column {name!r}: expected value indices (int, or float with NaN for "
            f"missing), got dtype {col.dtype}"
        )
    bad = (out != MISSING) & ((out < 0) | (out >= size))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SpecError(
            f"data column {name!r}, row {i}: value index {int(out[i])} is outside 0..{size - 1} "
            f"(-1 or NaN: missing)"
        )
    return out


def as_matrix(graph: FactorGraph, data: object) -> np.ndarray:
    """``data`` (array or mapping, see the module) as value indices ``(N, n)``, -1 missing."""
    names = graph.variable_names
    if isinstance(data, Mapping):
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise SpecError(f"data: unknown variable {unknown[0]!r} (declared: {list(names)})")
        if not data:
            raise SpecError("data: no column given")
        rows = None
        cols = {}
        for name in data:
            cols[name] = _column(name, data[name], graph.variable(name).size, rows)
            rows = cols[name].shape[0]
        out = np.full((rows, len(names)), MISSING, dtype=np.intp)
        for j, name in enumerate(names):
            if name in cols:
                out[:, j] = cols[name]
        return out
    arr = np.asarray(data)
    if arr.ndim != 2 or arr.shape[1] != len(names):
        raise SpecError(
            f"data: expected an array of shape (N, {len(names)}) (one column per variable, "
            f"in the graph's order), got shape {list(arr.shape)}"
        )
    out = np.empty(arr.shape, dtype=np.intp)
    for j, var in enumerate(graph.variables):
        out[:, j] = _column(var.name, arr[:, j], var.size, None)
    return out


def check_tables_only(graph: FactorGraph, who: str) -> None:
    """Learning fits tables: every factor must be a :class:`TabularFactor` without context."""
    for f in graph.factors:
        if type(f) is not TabularFactor:
            raise SpecError(f"{who}: factor {f.name!r} is not a table (only tables are learned)")
