"""Read and write the UAI 2014 competition's result files: ``.MAR``, ``.PR`` and ``.MAP``.

The layouts, as the reference solutions of UAI 2014 are written (white space free; a
header word on the first line, then the numbers)::

    MAR                                  PR                   MAP
    n  c_0 p_0,0 … p_0,c0-1  c_1 …       log10(Z)             n  x_0 x_1 … x_{n-1}

- ``.MAR``: for every variable of the model (observed ones included: a point mass on
  the observed value), its domain size and its marginal probabilities given the evidence.
- ``.PR``: log10 of the partition function with the evidence (for a Bayesian network
  log10 P(e)); ``-inf`` when it is zero.
- ``.MAP``: the value index of every variable in the most probable assignment (observed
  ones at their values).

Older competitions put a sample count (``1``) after the header; the reader accepts that
too. Writing uses Python's shortest round-trip decimals, so read(write(x)) == x bitwise.
Errors name the file and line (:class:`~pgm.formats.FormatError`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pgm.errors import SpecError
from pgm.formats._common import NUMBER, Words, read_text
from pgm.formats.errors import FormatError

__all__ = [
    "TASKS",
    "UaiResult",
    "format_result",
    "parse_result",
    "read_result",
    "write_result",
]

TASKS = ("MAR", "PR", "MAP")


@dataclass(frozen=True, eq=False)
class UaiResult:
    """One result file's content.

    | field     | task | type                           | meaning                           |
    |-----------|------|--------------------------------|-----------------------------------|
    | task      | all  | ``"MAR"``, ``"PR"``, ``"MAP"`` | the header                        |
    | marginals | MAR  | tuple of (c_v,) float arrays   | p(x_v | e) of every variable      |
    | log10_z   | PR   | float                          | log10 Z (``-inf`` when Z = 0)     |
    | assignment| MAP  | tuple of int                   | value index of every variable     |
    """

    task: str
    marginals: tuple[np.ndarray, ...] = ()
    log10_z: float = math.nan
    assignment: tuple[int, ...] = ()


class _Words(Words):
    def __init__(self, text: str, source: str) -> None:
        super().__init__(text, source)
        self.last_line = max(1, len(text.splitlines()))

    def integer(self, what: str) -> int:
        w = self.word(what)
        if not w.isdigit():
            raise self.error(f"expected {what} (a non-negative integer), got {w!r}", self.pos - 1)
        return int(w)

    def number(self, what: str, allow_minus_inf: bool = False) -> float:
        w = self.word(what)
        if allow_minus_inf and w.lower() in ("-inf", "-infinity"):
            return -math.inf
        if not NUMBER.fullmatch(w):
            raise self.error(f"expected {what} (a decimal number), got {w!r}", self.pos - 1)
        return float(w)

    def done(self) -> None:
        if self.pos < len(self.words):
            raise self.error(f"unexpected {self.words[self.pos]!r} after the result")


def parse_result(text: str, source: str = "<string>") -> UaiResult:
    """A result file's content from its text (module doc)."""
    words = _Words(text, source)
    task = words.word("MAR, PR or MAP").upper()
    if task not in TASKS:
        raise words.error(f"expected the header MAR, PR or MAP, got {words.words[0]!r}", 0)
    body = words.words[1:]
    if task == "PR":
        if len(body) == 2 and body[0] == "1":  # an older file's sample count
            words.pos += 1
        value = words.number("log10 Z", allow_minus_inf=True)
        words.done()
        return UaiResult(task, log10_z=value)
    start = words.pos
    try:
        result = _parse_vectors(words, task)
    except FormatError:
        if not body or body[0] != "1":
            raise
        words.pos = start + 1  # perhaps an older file's sample count of 1
        try:
            result = _parse_vectors(words, task)
        except FormatError:
            words.pos = start
            result = _parse_vectors(words, task)  # report the first reading's error
    return result


def _parse_vectors(words: _Words, task: str) -> UaiResult:
    n = words.integer("the number of variables")
    if task == "MAP":
        values = tuple(words.integer(f"the value of variable {v}") for v in range(n))
        words.done()
        return UaiResult(task, assignment=values)
    marginals = []
    for v in range(n):
        c = words.integer(f"the domain size of variable {v}")
        p = np.array([words.number(f"a probability of variable {v}") for _ in range(c)])
        marginals.append(p)
    words.done()
    return UaiResult(task, marginals=tuple(marginals))


def read_result(path: str | Path) -> UaiResult:
    """Read a ``.MAR``, ``.PR`` or ``.MAP`` file (gzip when it ends in ``.gz``)."""
    text, source = read_text(path)
    return parse_result(text, source)


def format_result(
    task: str,
    *,
    marginals: Sequence[np.ndarray] | None = None,
    log10_z: float | None = None,
    assignment: Sequence[int] | None = None,
) -> str:
    """The text of a result file: ``task`` and the one field it needs (module doc)."""
    if task == "MAR":
        if marginals is None:
            raise SpecError("format_result: MAR needs marginals")
        parts = [str(len(marginals))]
        for v, p in enumerate(marginals):
            p = np.asarray(p, dtype=np.float64)
            if p.ndim != 1 or p.size == 0 or not np.isfinite(p).all() or (p < 0).any():
                raise SpecError(
                    f"format_result: the marginal of variable {v} must be a non-empty vector "
                    f"of finite non-negative numbers, got {p!r}"
                )
            parts += [str(p.size), *map(repr, p.tolist())]
        return "MAR\n" + " ".join(parts) + "\n"
    if task == "PR":
        if log10_z is None or math.isnan(log10_z) or log10_z == math.inf:
            raise SpecError(f"format_result: PR needs a log10 Z (a number or -inf), got {log10_z}")
        return f"PR\n{'-inf' if log10_z == -math.inf else repr(float(log10_z))}\n"
    if task == "MAP":
        if assignment is None:
            raise SpecError("format_result: MAP needs an assignment")
        values = [int(x) for x in assignment]
        if any(x < 0 for x in values):
            raise SpecError(f"format_result: MAP values must be indices >= 0, got {values}")
        return "MAP\n" + " ".join(map(str, [len(values), *values])) + "\n"
    raise SpecError(f"format_result: unknown task {task!r}; tasks: {', '.join(TASKS)}")


def write_result(path: str | Path, task: str, **fields) -> None:
    """Write ``format_result(task, **fields)`` to ``path``."""
    Path(path).write_text(format_result(task, **fields), encoding="utf-8")
