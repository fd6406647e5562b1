"""Generic discrete factor graphs with neural and tabular factors, and inference backends.

Knows nothing about robots: the paper's graphs are presets built with this public API.
"""

from __future__ import annotations

from pgm.context import Context
from pgm.draw import draw_png, to_dot
from pgm.errors import SpecError
from pgm.factors import FactorNetwork, NeuralFactor, TabularFactor
from pgm.graph import FactorGraph
from pgm.infer import BACKENDS, Candidates, infer, make_backend, search
from pgm.presets import fig5_graph, kent2021_graph
from pgm.score import score
from pgm.spec import graph_from_spec, graph_to_spec, load_graph, load_weights, save_graph
from pgm.tables import LogTables, evaluate
from pgm.variables import Variable

__all__ = [
    "BACKENDS",
    "Candidates",
    "Context",
    "FactorGraph",
    "FactorNetwork",
    "LogTables",
    "NeuralFactor",
    "SpecError",
    "TabularFactor",
    "Variable",
    "draw_png",
    "evaluate",
    "fig5_graph",
    "graph_from_spec",
    "graph_to_spec",
    "infer",
    "kent2021_graph",
    "load_graph",
    "load_weights",
    "make_backend",
    "save_graph",
    "score",
    "search",
    "to_dot",
]
