"""Drawing a factor graph: Graphviz DOT text, or a PNG rendered with matplotlib (Agg).

Layout of the PNG: three rows, context inputs on top, factors in the middle, variables at
the bottom; within a row nodes are ordered by the mean position of their neighbours
(one barycentre sweep), which untangles chains like Fig. 5.
"""

from __future__ import annotations

import json
from pathlib import Path

from pgm.factors import NeuralFactor
from pgm.graph import FactorGraph

__all__ = ["draw_png", "to_dot"]


def to_dot(graph: FactorGraph) -> str:
    """Graphviz DOT text: variables as ellipses, factors as boxes, contexts as grey ellipses."""
    q = json.dumps
    lines = ["graph factor_graph {", "  rankdir=TB;"]
    for c in graph.contexts:
        lines.append(
            f"  {q('ctx:' + c)} [label={q(c)}, shape=ellipse, style=filled, fillcolor=grey80];"
        )
    for v in graph.variables:
        lines.append(f"  {q('var:' + v.name)} [label={q(f'{v.name} ({v.size})')}, shape=ellipse];")
    for f in graph.factors:
        kind = "neural " + str(list(f.hidden)) if isinstance(f, NeuralFactor) else "table"
        label = f"φ {f.name}\\n{kind}"
        lines.append(f'  {q("fac:" + f.name)} [label="{label}", shape=box];')
        for v in f.scope:
            lines.append(f"  {q('fac:' + f.name)} -- {q('var:' + v)};")
        for c in f.context:
            lines.append(f"  {q('ctx:' + c)} -- {q('fac:' + f.name)} [style=dashed];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _layout(graph: FactorGraph) -> dict[str, tuple[float, float]]:
    variables = list(graph.variable_names)
    factors = [f.name for f in graph.factors]
    contexts = list(graph.contexts)
    pos: dict[str, tuple[float, float]] = {}

    def spread(names: list[str], y: float) -> None:
        for i, n in enumerate(names):
            pos[n] = ((i + 0.5) / max(len(names), 1), y)

    spread(["var:" + v for v in variables], 0.0)
    # factors at the mean x of their variables, then variables at the mean of their factors
    fx = {f.name: sum(pos["var:" + v][0] for v in f.scope) / len(f.scope) for f in graph.factors}
    spread(["fac:" + n for n in sorted(factors, key=lambda n: (fx[n], factors.index(n)))], 1.0)
    vx = {}
    for v in variables:
        xs = [pos["fac:" + f.name][0] for f in graph.factors if v in f.scope]
        vx[v] = sum(xs) / len(xs) if xs else pos["var:" + v][0]
    spread(["var:" + v for v in sorted(variables, key=lambda v: (vx[v], variables.index(v)))], 0.0)
    cx = {}
    for c in contexts:
        xs = [pos["fac:" + f.name][0] for f in graph.factors if c in f.context]
        cx[c] = sum(xs) / len(xs) if xs else 0.5
    spread(["ctx:" + c for c in sorted(contexts, key=lambda c: (cx[c], contexts.index(c)))], 2.0)
    return pos


def draw_png(graph: FactorGraph, path: str | Path, dpi: int = 120) -> Path:
    """Render ``graph`` to a PNG file at ``path`` (matplotlib's Agg canvas, no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    pos = _layout(graph)
    width = max(6.0, 0.9 * max(len(graph.variables), len(graph.factors), len(graph.contexts)))
    fig = Figure(figsize=(width, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96))
    ax.set_axis_off()
    for f in graph.factors:
        fx, fy = pos["fac:" + f.name]
        for v in f.scope:
            x, y = pos["var:" + v]
            ax.plot([fx, x], [fy, y], color="black", lw=1.0, zorder=1)
        for c in f.context:
            x, y = pos["ctx:" + c]
            ax.plot([fx, x], [fy, y], color="grey", lw=0.8, ls="--", zorder=1)
    for v in graph.variables:
        x, y = pos["var:" + v.name]
        ax.scatter([x], [y], s=900, color="white", edgecolors="black", zorder=2)
        ax.text(x, y, v.name, ha="center", va="center", fontsize=9, zorder=3)
    for f in graph.factors:
        x, y = pos["fac:" + f.name]
        color = "tab:orange" if isinstance(f, NeuralFactor) else "tab:blue"
        ax.scatter([x], [y], s=220, marker="s", color=color, zorder=2)
        ax.text(x, y + 0.17, f.name, ha="center", va="bottom", fontsize=7, zorder=3)
    for c in graph.contexts:
        x, y = pos["ctx:" + c]
        ax.scatter([x], [y], s=900, color="lightgrey", edgecolors="black", zorder=2)
        ax.text(x, y, c, ha="center", va="center", fontsize=9, zorder=3)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.4, 2.4)
    fig.savefig(path, dpi=dpi)
    return path
