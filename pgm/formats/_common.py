"""Helpers shared by the BIF and UAI readers: file text, numbers, factor names."""

from __future__ import annotations

import gzip
import re
from collections.abc import Sequence
from pathlib import Path

from pgm.formats.errors import FormatError

__all__ = ["NUMBER", "Words", "cpt_name", "read_text"]

# A decimal number as written in network files: no sign tricks, no nan/inf, no
# underscores (float() alone would accept "inf", "nan" and "1_0").
NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def read_text(path: str | Path) -> tuple[str, str]:
    """The UTF-8 text of ``path`` (gzip-compressed when it ends in ``.gz``) and its name."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"network file not found: {path}")
    raw = path.read_bytes()
    if path.suffix.lower() == ".gz":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError) as exc:
            raise FormatError(str(path), 1, f"not a readable gzip file ({exc})") from None
    try:
        return raw.decode("utf-8"), str(path)
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise FormatError(str(path), line, "the file is not UTF-8 text") from None


def cpt_name(child: str, parents: Sequence[str]) -> str:
    """Factor name of a conditional probability table, e.g. ``"P(either | lung, tub)"``."""
    return f"P({child} | {', '.join(parents)})" if parents else f"P({child})"


class Words:
    """White-space separated words of a text file with their line numbers, read in order
    (the UAI model and result readers); errors name the file and the line."""

    def __init__(self, text: str, source: str) -> None:
        self.words: list[str] = []
        self.lines: list[int] = []
        for number, line in enumerate(text.splitlines(), start=1):
            parts = line.split()
            self.words += parts
            self.lines += [number] * len(parts)
        self.source = source
        self.last_line = max(1, text.count("\n") + 1)
        self.pos = 0

    def error(self, message: str, pos: int | None = None) -> FormatError:
        """A FormatError at the line of word ``pos`` (default: the next one)."""
        pos = self.pos if pos is None else pos
        line = self.lines[pos] if pos < len(self.lines) else self.last_line
        return FormatError(self.source, line, message)

    def word(self, what: str) -> str:
        """The next word; an error naming ``what`` at the end of the file."""
        if self.pos >= len(self.words):
            raise self.error(f"unexpected end of file, expected {what}")
        self.pos += 1
        return self.words[self.pos - 1]
