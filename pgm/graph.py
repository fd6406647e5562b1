"""The factor graph: variables, context inputs and factors, with a networkx graph underneath.

The networkx graph is bipartite: variable nodes ``("variable", name)`` and factor nodes
``("factor", name)``, with an edge between a factor and each variable in its scope.
Context inputs are not nodes of the bipartite graph (they are always observed); the
drawing shows them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import networkx as nx
import numpy as np

from pgm.errors import SpecError
from pgm.factors import Factor, NeuralFactor, TabularFactor
from pgm.variables import Value, Variable

__all__ = ["FactorGraph"]


class FactorGraph:
    """Discrete variables, continuous context inputs and factors over them.

    | argument  | type                         | meaning                                   |
    |-----------|------------------------------|-------------------------------------------|
    | variables | sequence of :class:`Variable`| the discrete variables, in a fixed order  |
    | factors   | sequence of factors          | :class:`NeuralFactor` / :class:`TabularFactor` |
    | contexts  | sequence of str              | names of the continuous context inputs    |

    The graph binds every factor to the domain sizes of its scope (building seeded
    networks for neural factors that have none); ``graph.factors`` holds the bound ones.
    """

    def __init__(
        self,
        variables: Sequence[Variable],
        factors: Sequence[Factor],
        contexts: Sequence[str] = (),
    ) -> None:
        variables = tuple(variables)
        for v in variables:
            if not isinstance(v, Variable):
                raise SpecError(f"variables must be Variable objects, got {v!r}")
        if not variables:
            raise SpecError("a graph needs at least one variable")
        names = [v.name for v in variables]
        _check_unique("variable", names)
        if isinstance(contexts, str):
            raise SpecError(f"contexts must be a list of names, got {contexts!r}")
        contexts = tuple(contexts)
        if not all(isinstance(c, str) and c for c in contexts):
            raise SpecError(f"contexts must be non-empty strings, got {list(contexts)}")
        _check_unique("context", contexts)
        both = sorted(set(names) & set(contexts))
        if both:
            raise SpecError(f"name {both[0]!r} is declared both as a variable and as a context")
        index = {n: i for i, n in enumerate(names)}
        bound: list[Factor] = []
        for f in factors:
            if not isinstance(f, (NeuralFactor, TabularFactor)):
                raise SpecError(f"factors must be NeuralFactor or TabularFactor, got {f!r}")
            for v in f.scope:
                if v not in index:
                    raise SpecError(
                        f"factor {f.name!r}: unknown variable {v!r} in scope (declared: {names})"
                    )
            for c in f.context:
                if c not in contexts:
                    raise SpecError(
                        f"factor {f.name!r}: context {c!r} is not declared "
                        f"(declared contexts: {list(contexts)})"
                    )
            bound.append(f.bind([variables[index[v]].size for v in f.scope]))
        _check_unique("factor", [f.name for f in bound])
        self._variables = variables
        self._index = index
        self._contexts = contexts
        self._factors = tuple(bound)
        self._factor_index = {f.name: i for i, f in enumerate(bound)}
        g = nx.Graph()
        for v in variables:
            g.add_node(("variable", v.name), bipartite=0, size=v.size)
        for f in bound:
            g.add_node(("factor", f.name), bipartite=1, kind=_kind(f))
            for v in f.scope:
                g.add_edge(("factor", f.name), ("variable", v))
        self._nx = g
        self._sizes = tuple(v.size for v in variables)
        self._scope_axes = tuple(tuple(index[v] for v in f.scope) for f in bound)
        # The graph is immutable, so its orders are computed once.
        self._elimination_order = self._min_fill_order()
        self._expansion_order = self._max_cardinality_order()

    # -- structure -------------------------------------------------------------------
    @property
    def variables(self) -> tuple[Variable, ...]:
        return self._variables

    @property
    def variable_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self._variables)

    @property
    def contexts(self) -> tuple[str, ...]:
        return self._contexts

    @property
    def factors(self) -> tuple[Factor, ...]:
        return self._factors

    @property
    def sizes(self) -> tuple[int, ...]:
        """Domain size of each variable, in declaration order."""
        return self._sizes

    @property
    def joint_size(self) -> int:
        """Number of joint assignments (product of the domain sizes; Python int)."""
        out = 1
        for s in self.sizes:
            out *= s
        return out

    def variable(self, name: str) -> Variable:
        if name not in self._index:
            raise SpecError(f"unknown variable {name!r} (declared: {list(self.variable_names)})")
        return self._variables[self._index[name]]

    def variable_index(self, name: str) -> int:
        self.variable(name)
        return self._index[name]

    def factor(self, name: str) -> Factor:
        if name not in self._factor_index:
            raise SpecError(
                f"unknown factor {name!r} (declared: {[f.name for f in self._factors]})"
            )
        return self._factors[self._factor_index[name]]

    def neural_factors(self) -> Iterator[NeuralFactor]:
        return (f for f in self._factors if isinstance(f, NeuralFactor))

    def to_networkx(self) -> nx.Graph:
        """A copy of the bipartite variable-factor graph."""
        return self._nx.copy()

    def scope_axes(self, factor: Factor) -> tuple[int, ...]:
        """Variable indices of ``factor``'s scope, in scope order."""
        if isinstance(factor, str):
            factor = self.factor(factor)
        return self._scope_axes[self._factor_index[factor.name]]

    def interaction_graph(self) -> nx.Graph:
        """Variables (as indices) joined when they share a factor (the moral graph)."""
        g = nx.Graph()
        g.add_nodes_from(range(len(self._variables)))
        for f in self._factors:
            axes = self.scope_axes(f)
            for i in axes:
                for j in axes:
                    if i < j:
                        g.add_edge(i, j)
        return g

    def elimination_order(self) -> tuple[int, ...]:
        """Variable indices in the order ``exact`` and ``sample`` eliminate them (min-fill)."""
        return self._elimination_order

    def expansion_order(self) -> tuple[int, ...]:
        """Variable indices in the order ``beam`` assigns them (maximum cardinality)."""
        return self._expansion_order

    def _min_fill_order(self) -> tuple[int, ...]:
        """Greedy min-fill order (ties: min degree, then declaration order).

        On a tree or chain every elimination adds no fill-in, so the largest message is
        the largest factor; on loopy graphs min-fill keeps the induced width small.
        """
        g = self.interaction_graph()
        order: list[int] = []
        while g.number_of_nodes():
            best = None
            for v in sorted(g.nodes):
                nbrs = list(g.neighbors(v))
                fill = sum(
                    1
                    for a in range(len(nbrs))
                    for b in range(a + 1, len(nbrs))
                    if not g.has_edge(nbrs[a], nbrs[b])
                )
                key = (fill, len(nbrs), v)
                if best is None or key < best[0]:
                    best = (key, v, nbrs)
            _, v, nbrs = best
            for a in range(len(nbrs)):
                for b in range(a + 1, len(nbrs)):
                    g.add_edge(nbrs[a], nbrs[b])
            g.remove_node(v)
            order.append(v)
        return tuple(order)

    def _max_cardinality_order(self) -> tuple[int, ...]:
        """Order in which beam search assigns variables (a maximum-cardinality search).

        Connected components go largest first (the small independent ones, expanded
        last, cannot crowd the beam while the large one is being searched). Within a
        component the next variable is the one that completes the most factors (so
        partial scores count as many factors as possible), then the one with most
        already-assigned neighbours, then declaration order.
        """
        g = self.interaction_graph()
        scopes = [set(a) for a in self._scope_axes]
        components = sorted(
            (sorted(c) for c in nx.connected_components(g)), key=lambda c: (-len(c), c[0])
        )
        done: list[int] = []
        for component in components:
            seen: set[int] = set()
            while len(seen) < len(component):

                def key(v: int, seen: set[int] = seen) -> tuple[int, int, int]:
                    inside = seen | {v}
                    completes = sum(1 for s in scopes if v in s and s <= inside)
                    return (completes, sum(1 for u in g.neighbors(v) if u in seen), -v)

                best = max((v for v in component if v not in seen), key=key)
                done.append(best)
                seen.add(best)
        return tuple(done)

    # -- assignments -----------------------------------------------------------------
    def indices_of(self, assignment: Mapping[str, Value]) -> np.ndarray:
        """Value indices (shape ``(n,)``) of a complete assignment name → value."""
        unknown = sorted(set(assignment) - set(self._index))
        if unknown:
            raise SpecError(f"assignment: unknown variable {unknown[0]!r}")
        missing = [n for n in self.variable_names if n not in assignment]
        if missing:
            raise SpecError(f"assignment: no value for {missing}")
        return np.array([v.index(assignment[v.name]) for v in self._variables], dtype=np.intp)

    def assignment_of(self, indices: Sequence[int]) -> dict[str, Value]:
        """Assignment name → value from value indices (shape ``(n,)``)."""
        return {v.name: v.values[int(i)] for v, i in zip(self._variables, indices)}

    def __repr__(self) -> str:
        return (
            f"FactorGraph({len(self._variables)} variables, {len(self._factors)} factors, "
            f"contexts={list(self._contexts)}, joint_size={self.joint_size})"
        )


def _kind(f: Factor) -> str:
    return "neural" if isinstance(f, NeuralFactor) else "table"


def _check_unique(what: str, names: Sequence[str]) -> None:
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise SpecError(f"duplicate {what} name {n!r}")
        seen.add(n)
