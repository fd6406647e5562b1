"""A graph of tables as a pyAgrum ``MarkovRandomField`` (for side-by-side checks).

pyAgrum is imported only when :func:`to_pyagrum_mrf` runs (it is in the ``dev`` extra).
Variables keep the graph's names, with labels ``str(value)``; tables over the same set of
variables are multiplied into one factor (pyAgrum holds one factor per scope), and each
factor is scaled to a largest entry of 1 (which changes no posterior, and keeps
potentials such as exp(800) representable).

Why not pyAgrum's own ``.uai`` reader: pyAgrum 3.3.1's ``loadMRF`` reads a MARKOV
table with the scope's *first* variable varying fastest, where the UAI format has the
*last* one varying fastest; on the two-variable model ``P(x0) = (0.2, 0.8)``,
``f(x0, x1) = ((0.9, 0.1), (0.3, 0.7))`` with ``x1 = 0`` observed it answers
P(x0 = 0 | x1 = 0) = 0.692 instead of 0.429 (tests/pgm/test_uai2014.py checks it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pgm.errors import SpecError
from pgm.factors import TabularFactor
from pgm.graph import FactorGraph

__all__ = ["to_pyagrum_mrf"]


def to_pyagrum_mrf(graph: FactorGraph) -> Any:
    """The graph's tables as a ``pyagrum.MarkovRandomField`` (module doc)."""
    try:
        import pyagrum as gum
    except ImportError:
        raise ImportError("to_pyagrum_mrf needs pyagrum (pip install pyagrum)") from None
    merged: dict[tuple[int, ...], np.ndarray] = {}
    for f in graph.factors:
        if not isinstance(f, TabularFactor):
            raise SpecError(f"to_pyagrum_mrf: factor {f.name!r} is not a table")
        axes = graph.scope_axes(f)
        order = sorted(range(len(axes)), key=axes.__getitem__)
        key = tuple(axes[i] for i in order)
        table = np.transpose(f.log_potential, order)
        merged[key] = merged[key] + table if key in merged else np.array(table, dtype=float)
    mrf = gum.MarkovRandomField()
    for v in graph.variables:
        labels = [str(x) for x in v.values]
        var = gum.LabelizedVariable(v.name, v.name, 0)
        for label in labels:
            var.addLabel(label)
        mrf.add(var)
    names = graph.variable_names
    for key, table in merged.items():
        top = np.max(table)
        values = np.exp(table - top) if np.isfinite(top) else np.zeros(table.shape)
        factor = mrf.addFactor([names[a] for a in key])
        # pyAgrum fills a factor with its first variable varying fastest
        factor.fillWith(np.asarray(values).transpose().ravel().tolist())
    return mrf
