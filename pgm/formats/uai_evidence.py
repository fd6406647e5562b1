"""Read the UAI competition's evidence files (``.evid``), in both of their forms.

A ``.evid`` file lists observed variables of the ``.uai`` model beside it, as white-space
separated integers (line breaks carry no meaning):

- the **plain** form: ``n v_1 x_1 … v_n x_n`` (``n`` observed variables, each a 0-based
  variable index and a 0-based value index), e.g. Pedigree's ``37 10 0 13 0 …``;
- the **one-sample** form of UAI 2010–2014: ``1 n v_1 x_1 … v_n x_n`` (a sample count of
  1, then one plain evidence set), e.g. relational's ``1`` / ``7 756 1 …``.

The two are told apart by their length: a plain file has ``1 + 2n`` numbers (odd), a
one-sample file ``2 + 2n`` (even). A file of several samples (a count above 1) is refused:
one query answers one evidence set. An empty file, or ``0``, observes nothing. Errors
name the file and line (:class:`~pgm.formats.FormatError`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from pgm.formats._common import read_text
from pgm.formats.errors import FormatError
from pgm.graph import FactorGraph

__all__ = ["evidence_by_name", "format_evidence", "parse_evidence", "read_evidence"]


def parse_evidence(text: str, source: str = "<string>") -> dict[int, int]:
    """Variable index → value index from ``.evid`` text (either form; module doc)."""
    words: list[str] = []
    lines: list[int] = []
    for number, line in enumerate(text.splitlines(), start=1):
        parts = line.split()
        words += parts
        lines += [number] * len(parts)
    last_line = max(1, len(text.splitlines()))

    def line_of(pos: int) -> int:
        return lines[pos] if pos < len(lines) else last_line

    for pos, w in enumerate(words):
        if not w.isdigit():
            raise FormatError(source, line_of(pos), f"expected a non-negative integer, got {w!r}")
    numbers = [int(w) for w in words]
    if not numbers:
        return {}
    if len(numbers) % 2 == 1:  # plain: n, then n pairs
        start, count = 1, numbers[0]
    elif numbers[0] == 1:  # one-sample: a sample count of 1, n, then n pairs
        start, count = 2, numbers[1]
    else:  # even length without a sample count of 1: a broken plain file (or samples)
        raise FormatError(
            source,
            line_of(len(words) - 1),
            f"{numbers[0]} observed variables announced, which needs {2 * numbers[0]} "
            f"numbers after the count; the file has {len(numbers) - 1} (a one-sample file "
            f"starts with a sample count of 1; files of several samples are not supported)",
        )
    pairs = numbers[start:]
    if len(pairs) != 2 * count:
        raise FormatError(
            source,
            line_of(min(len(words), start + len(pairs)) - 1),
            f"{count} observed variables announced, which needs {2 * count} numbers after "
            f"the count; the file has {len(pairs)}",
        )
    out: dict[int, int] = {}
    for k in range(count):
        var, value = pairs[2 * k], pairs[2 * k + 1]
        if var in out:
            raise FormatError(source, line_of(start + 2 * k), f"variable {var} is observed twice")
        out[var] = value
    return out


def read_evidence(path: str | Path) -> dict[int, int]:
    """Read a ``.evid`` file (gzip when it ends in ``.gz``): variable index → value index."""
    text, source = read_text(path)
    return parse_evidence(text, source)


def evidence_by_name(
    graph: FactorGraph, evidence: Mapping[int, int], source: str = "evidence"
) -> dict[str, object]:
    """The evidence as ``{variable name: value}`` of ``graph`` (checked: index, value range).

    UAI evidence names variables and values by 0-based index, so this maps index ``v``
    to ``graph.variables[v]`` and value index ``x`` to its ``x``-th value.
    """
    out: dict[str, object] = {}
    n = len(graph.variables)
    for var, value in evidence.items():
        if not 0 <= var < n:
            raise FormatError(
                source, 1, f"variable index {var} is out of range (the model has {n} variables)"
            )
        variable = graph.variables[var]
        if not 0 <= value < len(variable.values):
            raise FormatError(
                source,
                1,
                f"value index {value} of variable {var} ({variable.name}) is out of range "
                f"(it has {len(variable.values)} values)",
            )
        out[variable.name] = variable.values[value]
    return out


def format_evidence(evidence: Mapping[int, int]) -> str:
    """The plain ``.evid`` text of ``evidence`` (variable index → value index)."""
    items = sorted(evidence.items())
    return " ".join(map(str, [len(items), *(x for pair in items for x in pair)])) + "\n"
