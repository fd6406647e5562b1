"""Factors: log-potentials over a scope of discrete variables.

Every factor answers two questions (duck-typed; no base class):

- ``table(context_matrix)``: log-potentials over its whole scope for ``P`` context
  rows, shape ``(P, *scope_sizes)``;
- ``log_potentials(indices, context_matrix)``: one log-potential per assignment, for a
  batch of ``N`` assignments (value indices, shape ``(N, len(scope))``) and ``N`` context
  rows (shape ``(N, len(context))``).

A factor is declared without knowing its variables' domains; the graph ``bind``\\ s it to
the domain sizes of its scope, which checks a table's shape and builds a network.
"""

from __future__ import annotations

from pgm.factors.neural import FactorNetwork, NeuralFactor
from pgm.factors.tabular import TabularFactor

__all__ = ["Factor", "FactorNetwork", "NeuralFactor", "TabularFactor"]

Factor = NeuralFactor | TabularFactor
