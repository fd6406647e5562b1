"""Without pgmpy, ``pgm.interop`` imports, and its functions say which extra to install.

pgmpy's absence is simulated by a ``None`` entry in ``sys.modules`` (Python's own way to
make ``import pgmpy`` raise ImportError), so this runs whether pgmpy is installed or not.
"""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest

import pgm
from pgm import FactorGraph, TabularFactor, Variable


@pytest.fixture
def interop_without_pgmpy(monkeypatch):
    """``pgm.interop`` imported afresh while every ``pgmpy`` module is unimportable."""
    for name in [m for m in sys.modules if m == "pgmpy" or m.startswith("pgmpy.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pgmpy", None)
    with pytest.raises(ImportError):
        import pgmpy  # noqa: F401  (the simulation holds)
    # a fresh import, so nothing of pgmpy is left from an earlier import (both the
    # module and the package attribute are restored after the test)
    monkeypatch.delitem(sys.modules, "pgm.interop", raising=False)
    monkeypatch.delattr(pgm, "interop", raising=False)
    return importlib.import_module("pgm.interop")


def test_from_pgmpy_names_the_extra(interop_without_pgmpy):
    with pytest.raises(ImportError, match=r"pip install 'gaitgraph\[pgmpy\]'"):
        interop_without_pgmpy.from_pgmpy(object())


def test_to_pgmpy_names_the_extra(interop_without_pgmpy):
    graph = FactorGraph([Variable("a", [0, 1])], [TabularFactor("pa", ["a"], np.log([0.3, 0.7]))])
    with pytest.raises(ImportError, match=r"gaitgraph\[pgmpy\]"):
        interop_without_pgmpy.to_pgmpy(graph)
