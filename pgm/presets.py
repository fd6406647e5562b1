"""The paper's graphs, built with the public API (peers of any user graph).

Domains come in as plain data, a mapping name → list of values (the package
``cpg`` keeps the defaults; ``pgm`` does not import it). Context inputs: ``E`` (average
obstacle height, m) and ``B`` (desired curvature, 1/m). Without trained weights the
networks are initialised from ``seed`` (each factor gets its own stream derived from it).

``fig5_graph`` (the paper's Fig. 5, our reading):

| factor | scope          | context | hidden |
|--------|----------------|---------|--------|
| h      | h              | E       | []     |
| b      | b              | E       | []     |
| d      | d              | E       | []     |
| a1     | a1             | B       | []     |
| a2     | a2, a1         | B       | []     |
| k2     | k2             | E, B    | [10]   |
| k_i    | k_i, k_{i-1}   | E, B    | [10]   |  i = 3..6

``kent2021_graph`` (Kent et al. [7], our reading): the same parameters without ``d``
(the step shape was fixed to an ellipse there) and the same conditional structure, with
larger networks: two hidden layers of 32 units for the gait factors and one of 16 for
the others.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from pgm.errors import SpecError
from pgm.factors import NeuralFactor
from pgm.graph import FactorGraph
from pgm.variables import Value, Variable

__all__ = ["FIG5_VARIABLES", "KENT2021_VARIABLES", "fig5_graph", "kent2021_graph"]

FIG5_VARIABLES = ("d", "k2", "k3", "k4", "k5", "k6", "a1", "a2", "b", "h")
KENT2021_VARIABLES = ("k2", "k3", "k4", "k5", "k6", "a1", "a2", "b", "h")


def _factor_seed(seed: int, i: int) -> int:
    return int(np.random.SeedSequence([int(seed), i]).generate_state(1)[0])


def _build(
    names: Sequence[str],
    domains: Mapping[str, Sequence[Value]],
    seed: int,
    small: tuple[int, ...],
    gait: tuple[int, ...],
) -> FactorGraph:
    if not isinstance(domains, Mapping):
        raise SpecError(f"domains must be a mapping name -> list of values, got {domains!r}")
    missing = [n for n in names if n not in domains]
    if missing:
        raise SpecError(f"domains: no values for {missing} (needs {list(names)})")
    variables = [Variable(n, list(domains[n])) for n in names]
    decl: list[tuple[str, list[str], list[str], tuple[int, ...]]] = []
    for n in ("h", "b", "d"):
        if n in names:
            decl.append((n, [n], ["E"], small))
    decl.append(("a1", ["a1"], ["B"], small))
    decl.append(("a2", ["a2", "a1"], ["B"], small))
    decl.append(("k2", ["k2"], ["E", "B"], gait))
    for i in range(3, 7):
        decl.append((f"k{i}", [f"k{i}", f"k{i - 1}"], ["E", "B"], gait))
    factors = [
        NeuralFactor(name, scope, context, hidden, seed=_factor_seed(seed, i))
        for i, (name, scope, context, hidden) in enumerate(decl)
    ]
    return FactorGraph(variables, factors, contexts=["E", "B"])


def fig5_graph(domains: Mapping[str, Sequence[Value]], seed: int = 0) -> FactorGraph:
    """The paper's Fig. 5 graph over ``d, k2..k6, a1, a2, b, h`` (see the module table)."""
    return _build(FIG5_VARIABLES, domains, seed, small=(), gait=(10,))


def kent2021_graph(domains: Mapping[str, Sequence[Value]], seed: int = 0) -> FactorGraph:
    """The Kent et al. [7] graph: no ``d``, larger networks (see the module table)."""
    return _build(KENT2021_VARIABLES, domains, seed, small=(16,), gait=(32, 32))
