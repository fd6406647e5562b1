"""The factor graph: variables, context inputs and factors, with a networkx view.

The networkx view (:meth:`FactorGraph.to_networkx`) is bipartite: variable nodes
``("variable", name)`` and factor nodes ``("factor", name)``, with an edge between a
factor and each variable in its scope.
Context inputs are not nodes of the bipartite graph (they are always observed); the
drawing shows them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import networkx as nx
import numpy as np

from pgm.errors import SpecError
from pgm.factors import Factor, NeuralFactor
from pgm.orders import max_cardinality_order, min_fill_order
from pgm.variables import Value, Variable

__all__ = ["FactorGraph"]


class FactorGraph:
    """Discrete variables, continuous context inputs and factors over them.

    | argument  | type                         | meaning                                   |
    |-----------|------------------------------|-------------------------------------------|
    | variables | sequence of :class:`Variable`| the discrete variables, in a fixed order  |
    | factors   | sequence of factors          | :class:`pgm.factors.Factor` objects       |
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
        # a runtime protocol check inspects every attribute (~0.1 ms): once per class here,
        # which matters for UAI models of 25,000 tables
        follows: set[type] = set()

        def is_factor(obj: object) -> bool:
            if type(obj) in follows:
                return True
            if isinstance(obj, Factor):
                follows.add(type(obj))
                return True
            return False

        for f in factors:
            if not is_factor(f):
                raise SpecError(
                    f"factors must follow the pgm.factors.Factor protocol (name, scope, "
                    f"context, bind, table, log_potentials), got {f!r}"
                )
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
            b = f.bind([variables[index[v]].size for v in f.scope])
            if not is_factor(b):
                raise SpecError(f"factor {f.name!r}: bind() returned {b!r}, not a factor")
            bound.append(b)
        _check_unique("factor", [f.name for f in bound])
        self._variables = variables
        self._index = index
        self._contexts = contexts
        self._factors = tuple(bound)
        self._factor_index = {f.name: i for i, f in enumerate(bound)}
        self._sizes = tuple(v.size for v in variables)
        self._scope_axes = tuple(tuple(index[v] for v in f.scope) for f in bound)
        # The graph is immutable, so its orders are computed once per set of observed
        # variables, when first asked for (evidence reuses them; building stays cheap).
        self._orders: dict[tuple, Any] = {}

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
        """The bipartite variable-factor graph (a new networkx graph on every call).

        Built on demand, not with the graph: a UAI model of 62,500 tables spends about a
        second adding its networkx edges, which no inference needs."""
        g = nx.Graph()
        for v in self._variables:
            g.add_node(("variable", v.name), bipartite=0, size=v.size)
        for f in self._factors:
            g.add_node(("factor", f.name), bipartite=1, kind=_kind(f))
            for v in f.scope:
                g.add_edge(("factor", f.name), ("variable", v))
        return g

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

    def elimination_order(
        self, observed: frozenset[int] | set[int] = frozenset()
    ) -> tuple[int, ...]:
        """Variable indices in the order ``exact``, ``marginals`` and ``sample`` eliminate them.

        Greedy min-fill (ties: fewer neighbours, then declaration order) over the
        unobserved variables, with the ``observed`` ones (indices) removed from the
        interaction graph (conditioning cuts them out); the observed ones come first
        (their tables are sliced to one value, so eliminating them costs nothing).
        Cached per set of observed variables. On a tree or chain no elimination adds
        fill-in, so the largest message is the largest factor.
        """
        observed = frozenset(observed)
        key = ("eliminate", observed)
        if key not in self._orders:
            free = [i for i in range(len(self._variables)) if i not in observed]
            order = min_fill_order(len(self._variables), self._scope_axes, free)
            self._cache_order(key, tuple(sorted(observed)) + tuple(order))
        return self._orders[key]

    def expansion_order(self, observed: frozenset[int] | set[int] = frozenset()) -> tuple[int, ...]:
        """Variable indices in the order ``beam`` assigns them (maximum cardinality).

        Observed variables come first (they have one value). Then connected components
        of the unobserved part go largest first (the small independent ones, expanded
        last, cannot crowd the beam while the large one is being searched). Within a
        component the next variable is the one that completes the most factors (so
        partial scores count as many factors as possible), then the one with most
        already-assigned neighbours, then declaration order. Cached per observed set.
        """
        observed = frozenset(observed)
        key = ("expand", observed)
        if key not in self._orders:
            n = len(self._variables)
            scopes = [[i for i in s if i not in observed] for s in self._scope_axes]
            scopes = [s for s in scopes if s]
            g = nx.Graph()
            g.add_nodes_from(i for i in range(n) if i not in observed)
            for s in scopes:
                g.add_edges_from((a, b) for a in s for b in s if a < b)
            components = sorted(
                (sorted(c) for c in nx.connected_components(g)), key=lambda c: (-len(c), c[0])
            )
            order = max_cardinality_order(n, scopes, components)
            self._cache_order(key, tuple(sorted(observed)) + tuple(order))
        return self._orders[key]

    def memo(self, key: tuple, compute: Callable[[], Any]) -> Any:
        """``compute()``, cached on this graph under ``key`` (for costs derived from its
        structure, e.g. an elimination's cost per evidence pattern; bounded like the orders).
        """
        if key not in self._orders:
            self._cache_order(key, compute())
        return self._orders[key]

    def _cache_order(self, key: tuple, order: Any) -> None:
        if len(self._orders) >= _MAX_CACHED_ORDERS:  # bounded: evidence patterns can be many
            self._orders.pop(next(iter(self._orders)))
        self._orders[key] = order

    def evidence_indices(self, evidence: Mapping[str, Value] | None) -> dict[int, int]:
        """Evidence name → value as variable index → value index, checked.

        An unknown variable or a value outside its domain raises :class:`SpecError`
        naming both.
        """
        if evidence is None:
            return {}
        if not isinstance(evidence, Mapping):
            raise SpecError(f"evidence must be a mapping name -> value, got {evidence!r}")
        out: dict[int, int] = {}
        for name, value in evidence.items():
            if name not in self._index:
                raise SpecError(
                    f"evidence: unknown variable {name!r} (observed as {value!r}; "
                    f"declared: {list(self.variable_names)})"
                )
            var = self._variables[self._index[name]]
            try:
                out[self._index[name]] = var.index(value)
            except SpecError:
                raise SpecError(
                    f"evidence: {value!r} is not a value of variable {name!r} "
                    f"(its values: {list(var.values)})"
                ) from None
        return out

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


_MAX_CACHED_ORDERS = 64


def _kind(f: Factor) -> str:
    return "neural" if isinstance(f, NeuralFactor) else "table"


def _check_unique(what: str, names: Sequence[str]) -> None:
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise SpecError(f"duplicate {what} name {n!r}")
        seen.add(n)
