"""Read and write the UAI inference-competition format (MARKOV and BAYES preambles).

The format, white-space separated (line breaks carry no meaning)::

    MARKOV | BAYES
    n                        # number of variables
    c_0 c_1 ... c_{n-1}      # domain sizes
    m                        # number of factors
    k  v_1 ... v_k           # m scopes: a size, then variable indices
    ...
    N  t_1 ... t_N           # m tables, in the scopes' order: N = Π sizes of the scope,
    ...                      # in C order (the scope's last variable varies fastest)

Variables are named ``x0 … x{n-1}`` with values ``0 … c-1``. ``MARKOV`` factors are named
``f0 … f{m-1}`` with the file's scope order. In a ``BAYES`` file the last variable of a
scope is the child; its factor is ``P(child | parents)`` with scope ``(child, *parents)``
(the child first, as in BIF and as neural factors are). Entries are non-negative
potentials; a zero becomes a hard zero (−inf).

Writing picks, for every entry, the float whose ``numpy.log`` is exactly the stored
log-potential when one exists (always, for tables that came from a file), so
read → write → read gives bitwise-equal tables.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pgm.errors import SpecError
from pgm.factors import TabularFactor
from pgm.formats._common import NUMBER, Words, cpt_name, read_text
from pgm.formats.potentials import check_cpts, log_of, potentials_of
from pgm.graph import FactorGraph
from pgm.variables import Variable

__all__ = ["parse_uai", "read_uai", "write_uai"]

_NETWORKS = ("MARKOV", "BAYES")


class _Tokens(Words):
    """White-space separated tokens with their line numbers."""

    def integer(self, what: str, low: int = 0, high: int | None = None) -> int:
        text = self.word(what)
        if not text.isdigit():
            raise self.error(f"expected {what} (an integer), got {text!r}", self.pos - 1)
        value = int(text)
        if value < low or (high is not None and value > high):
            bound = f"{low}..{high}" if high is not None else f">= {low}"
            raise self.error(f"{what} must be {bound}, got {value}", self.pos - 1)
        return value

    def indices(self, count: int, n: int) -> list[int] | None:
        """The next ``count`` words as variable indices below ``n``, or None (nothing
        read) if any is not one: then :meth:`integer` reads them one by one and names
        the bad word."""
        chunk = self.words[self.pos : self.pos + count]
        if len(chunk) < count or not all(text.isdigit() for text in chunk):
            return None
        values = [int(text) for text in chunk]
        if max(values) >= n:
            return None
        self.pos += count
        return values

    def all_tables(self, shapes: list[tuple[int, ...]]) -> list[np.ndarray] | None:
        """Every table from here on at once, as log-potentials of ``shapes``: one
        validation pass, one conversion and one log over all entries, instead of a few
        numpy calls per table (62,500 tables in relational_1). None (nothing read) if
        anything is wrong; the table-by-table reading then finds it and names it."""
        words, pos = self.words, self.pos
        spans = []
        for shape in shapes:
            count = 1
            for size in shape:
                count *= size
            if pos >= len(words) or words[pos] != str(count):
                return None
            spans.append((pos + 1, count))
            pos += 1 + count
        if pos > len(words):
            return None
        flat: list[str] = []
        for start, count in spans:
            flat += words[start : start + count]
        if not all(NUMBER.fullmatch(text) for text in flat):
            return None
        values = np.array(flat, dtype=np.float64)
        if (values < 0).any():
            return None
        logs = log_of(values)
        self.pos = pos
        tables, offset = [], 0
        for (_, count), shape in zip(spans, shapes):
            tables.append(logs[offset : offset + count].reshape(shape))
            offset += count
        return tables

    def numbers(self, count: int, what: str) -> np.ndarray:
        start = self.pos
        if start + count > len(self.words):
            raise self.error(
                f"{what}: expected {count} numbers, the file ends after {len(self.words) - start}",
                len(self.words),
            )
        chunk = self.words[start : start + count]
        for i, text in enumerate(chunk):
            if not NUMBER.fullmatch(text):
                raise self.error(f"{what}: bad number {text!r}", start + i)
        values = np.array(chunk, dtype=np.float64)
        if (values < 0).any():
            i = int(np.argmax(values < 0))
            raise self.error(f"{what}: negative potential {chunk[i]}", start + i)
        self.pos += count
        return values


def parse_uai(text: str, source: str = "<string>") -> FactorGraph:
    """A graph of tabular factors from UAI text (see the module doc)."""
    tokens = _Tokens(text, source)
    network = tokens.word("MARKOV or BAYES")
    if network.upper() not in _NETWORKS:
        raise tokens.error(f"expected MARKOV or BAYES, got {network!r}", 0)
    network = network.upper()
    n = tokens.integer("the number of variables", low=1)
    sizes = [tokens.integer(f"the domain size of x{i}", low=1) for i in range(n)]
    m = tokens.integer("the number of factors")
    scopes: list[tuple[list[int], int]] = []
    for j in range(m):
        line_pos = tokens.pos
        k = tokens.integer(f"the scope size of factor {j}", low=1, high=n)
        scope = tokens.indices(k, n) or [
            tokens.integer(f"a variable of factor {j}", high=n - 1) for _ in range(k)
        ]
        if len(set(scope)) != k:
            raise tokens.error(f"factor {j}: a variable appears twice in {scope}", line_pos)
        scopes.append((scope, line_pos))
    shapes = [tuple(sizes[v] for v in scope) for scope, _ in scopes]
    fast = tokens.all_tables(shapes)
    factors = []
    children: dict[int, int] = {}
    for j, (scope, scope_pos) in enumerate(scopes):
        shape = shapes[j]
        if fast is not None:
            table = fast[j]
        else:
            expected = int(np.prod(shape))
            count_pos = tokens.pos
            count = tokens.integer(f"the table size of factor {j}")
            if count != expected:
                raise tokens.error(
                    f"factor {j}: the table has {count} entries, its scope "
                    f"{[f'x{v}' for v in scope]} needs {expected} "
                    f"(= {' x '.join(map(str, shape))})",
                    count_pos,
                )
            table = log_of(tokens.numbers(count, f"factor {j}").reshape(shape))
        names = [f"x{v}" for v in scope]
        if network == "BAYES":
            child = scope[-1]
            if child in children:
                raise tokens.error(
                    f"factor {j}: x{child} is the child of factors {children[child]} and {j}",
                    scope_pos,
                )
            children[child] = j
            names = [names[-1], *names[:-1]]
            table = np.moveaxis(table, -1, 0)
            factors.append(TabularFactor(cpt_name(names[0], names[1:]), names, table))
        else:
            factors.append(TabularFactor(f"f{j}", names, table))
    if tokens.pos < len(tokens.words):
        raise tokens.error(f"unexpected {tokens.words[tokens.pos]!r} after the last table")
    variables = [Variable(f"x{i}", list(range(size))) for i, size in enumerate(sizes)]
    return FactorGraph(variables, factors)


def read_uai(path: str | Path) -> FactorGraph:
    """Read a ``.uai`` file (``MARKOV`` or ``BAYES``; gzip when it ends in ``.gz``)."""
    text, source = read_text(path)
    return parse_uai(text, source)


def write_uai(graph: FactorGraph, path: str | Path, network: str = "MARKOV") -> None:
    """Write a graph of tabular factors to ``path`` in UAI format.

    ``network="MARKOV"`` writes every factor with its scope order. ``"BAYES"`` needs one
    factor per variable, each a conditional table of its first scope variable (the
    child, written last in the file's scope); it is checked to sum to 1 over the child
    within 1e-6. Variable names and values are not stored (UAI has none); reading the
    file back names them ``x0 …`` and ``0 …``. A table whose potentials float64 cannot
    hold (a log-potential above 709 or a finite one below −745) is an error.
    """
    text = format_uai(graph, network)
    Path(path).write_text(text, encoding="utf-8")


def format_uai(graph: FactorGraph, network: str = "MARKOV") -> str:
    """The UAI text :func:`write_uai` writes."""
    if network not in _NETWORKS:
        raise SpecError(f"write_uai: network must be 'MARKOV' or 'BAYES', got {network!r}")
    for f in graph.factors:
        if not isinstance(f, TabularFactor):
            raise SpecError(f"write_uai: factor {f.name!r} is not a table (UAI holds tables)")
    if network == "BAYES":
        check_cpts(graph, "write_uai: BAYES")
    scopes: list[tuple[int, ...]] = []
    tables: list[np.ndarray] = []
    for f in graph.factors:
        axes = tuple(graph.variable_index(v) for v in f.scope)
        table = f.log_potential
        if network == "BAYES":
            axes = (*axes[1:], axes[0])
            table = np.moveaxis(table, 0, -1)
        scopes.append(axes)
        tables.append(potentials_of(table, f"write_uai: factor {f.name!r}"))
    lines = [network, str(len(graph.variables)), " ".join(map(str, graph.sizes))]
    lines.append(str(len(scopes)))
    lines += [" ".join(map(str, (len(s), *s))) for s in scopes]
    lines.append("")
    for q in tables:
        lines.append(str(q.size))
        lines.append(" ".join(map(repr, q.ravel().tolist())))
        lines.append("")
    return "\n".join(lines)
