"""cpg/'s modules import each other one way (issue 22): no circle, not even through an
import inside a function (the integrators' registry sits above the integrators)."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

CPG = Path(__file__).resolve().parents[2] / "cpg"


def _imports(file: Path) -> set[str]:
    """The cpg modules ``file`` imports anywhere in it (top level or in a function)."""
    found = set()
    for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cpg."):
            found.add(node.module.split(".")[1])
        elif isinstance(node, ast.ImportFrom) and node.module == "cpg":
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names if a.name.startswith("cpg.")}
    return found


def test_the_modules_of_cpg_import_each_other_without_a_circle():
    modules = {p.stem: p for p in CPG.glob("*.py") if p.name != "__init__.py"}
    graph = nx.DiGraph()
    graph.add_nodes_from(modules)
    for name, file in modules.items():
        graph.add_edges_from((name, other) for other in _imports(file) & set(modules))
    assert ("convergence", "integrators") in graph.edges  # the scan sees the imports
    assert ("integrators", "fast") in graph.edges and ("fast", "stability") in graph.edges
    assert list(nx.simple_cycles(graph)) == []
