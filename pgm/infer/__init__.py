"""Inference backends behind one contract, chosen by name from one registry.

``infer(graph, context, top_k, backend="exact", **options) -> Candidates``. Every
backend evaluates the factors once at the context (:func:`pgm.tables.evaluate`), then
searches over the tables. ``Candidates.stats`` holds ``tables_ms`` (factor evaluation)
and ``search_ms``.

| name        | class        | guarantee                                   |
|-------------|--------------|---------------------------------------------|
| `enumerate` | Enumerate    | exact, joint ≤ limit                        |
| `exact`     | Exact        | exact top-k on any graph                    |
| `beam`      | BeamSearch   | approximate; exact at full width            |
| `sample`    | Sampler      | samples exactly; top-k among distinct draws |
| `pyro`      | PyroMAP      | exact MAP; 2..k from temperature-1 draws    |
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import fields
from types import MappingProxyType
from typing import Any

from pgm.context import Context
from pgm.errors import SpecError
from pgm.graph import FactorGraph
from pgm.infer.beam import BeamSearch
from pgm.infer.candidates import Candidates, rank
from pgm.infer.enumerate import Enumerate
from pgm.infer.exact import Exact
from pgm.infer.pyro import PyroMAP
from pgm.infer.sample import Sampler
from pgm.tables import LogTables, evaluate

__all__ = [
    "BACKENDS",
    "BeamSearch",
    "Candidates",
    "Enumerate",
    "Exact",
    "PyroMAP",
    "Sampler",
    "infer",
    "make_backend",
    "search",
]

BACKENDS: Mapping[str, type] = MappingProxyType(
    {
        "beam": BeamSearch,
        "enumerate": Enumerate,
        "exact": Exact,
        "pyro": PyroMAP,
        "sample": Sampler,
    }
)


def make_backend(name: str, **options: Any):
    """The backend registered as ``name``, configured with ``options``."""
    if name not in BACKENDS:
        raise SpecError(f"unknown backend {name!r}; known backends: {', '.join(sorted(BACKENDS))}")
    cls = BACKENDS[name]
    known = [f.name for f in fields(cls)]
    bad = sorted(set(options) - set(known))
    if bad:
        raise SpecError(
            f"backend {name!r} has no option {bad[0]!r} (options: {', '.join(known) or 'none'})"
        )
    return cls(**options)


def _check_top_k(top_k: object) -> int:
    if isinstance(top_k, bool) or not isinstance(top_k, int) or top_k < 1:
        raise SpecError(f"top_k must be a positive integer, got {top_k!r}")
    return top_k


def search(backend, graph: FactorGraph, tables: LogTables, top_k: int = 1) -> Candidates:
    """Run ``backend`` on already evaluated ``tables`` (skips the factor networks)."""
    top_k = _check_top_k(top_k)
    t0 = time.perf_counter()
    indices, stats = backend.search(graph, tables, top_k)
    result = rank(graph, tables, indices, top_k, backend.name, stats)
    return result.with_stats(search_ms=(time.perf_counter() - t0) * 1e3)


def infer(
    graph: FactorGraph,
    context: Context | Mapping[str, float] | None = None,
    top_k: int = 1,
    backend: str | object = "exact",
    **options: Any,
) -> Candidates:
    """Top-``k`` assignments of ``graph`` at ``context``, best first.

    ``backend`` is a registry name (with ``options`` for its constructor) or a backend
    object. ``stats`` gains ``tables_ms`` (factor evaluation) and ``search_ms``.
    """
    be = make_backend(backend, **options) if isinstance(backend, str) else backend
    if options and not isinstance(backend, str):
        raise SpecError("options are only accepted with a backend name")
    top_k = _check_top_k(top_k)
    t0 = time.perf_counter()
    tables = evaluate(graph, context)
    tables_ms = (time.perf_counter() - t0) * 1e3
    result = search(be, graph, tables, top_k)
    return result.with_stats(tables_ms=tables_ms)
