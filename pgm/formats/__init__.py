"""Standard network files: BIF and UAI readers, a UAI writer, and shipped networks.

``read_graph(path)`` picks the reader from the suffix (``.bif``, ``.uai``, either with
``.gz``); ``read_evidence`` / ``read_result`` / ``write_result`` handle the UAI
competition's ``.evid``, ``.MAR``, ``.PR`` and ``.MAP`` files; ``load_network(name)``
reads a network shipped in ``pgm/data`` (``"asia"``, ``"alarm"``). Malformed files
raise :class:`FormatError` (a ``SpecError``) naming the file and line. Nothing is
evaluated or unpickled.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from pgm.errors import SpecError
from pgm.formats.bif import parse_bif, read_bif
from pgm.formats.errors import FormatError
from pgm.formats.uai import format_uai, parse_uai, read_uai, write_uai
from pgm.formats.uai_evidence import (
    evidence_by_name,
    format_evidence,
    parse_evidence,
    read_evidence,
)
from pgm.formats.uai_results import (
    UaiResult,
    format_result,
    parse_result,
    read_result,
    write_result,
)
from pgm.graph import FactorGraph

__all__ = [
    "NETWORKS",
    "FormatError",
    "UaiResult",
    "evidence_by_name",
    "format_evidence",
    "format_result",
    "format_uai",
    "load_network",
    "network_format",
    "parse_bif",
    "parse_evidence",
    "parse_result",
    "parse_uai",
    "read_bif",
    "read_evidence",
    "read_graph",
    "read_result",
    "read_uai",
    "write_result",
    "write_uai",
]

NETWORKS = ("alarm", "asia")
"""Networks shipped as package data (bnlearn's BIF files; see pgm/data/README.md)."""


def _format_suffix(path: Path) -> str:
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes = suffixes[:-1]
    return suffixes[-1] if suffixes else ""


def network_format(path: str | Path) -> str | None:
    """``".bif"`` or ``".uai"`` when ``path`` names a network file (either optionally
    ``.gz``-compressed), else ``None``: the one suffix rule of :func:`read_graph`, which
    the command line follows too."""
    kind = _format_suffix(Path(path))
    return kind if kind in (".bif", ".uai") else None


def read_graph(path: str | Path) -> FactorGraph:
    """Read a ``.bif`` or ``.uai`` file (optionally ``.gz``-compressed) into a graph."""
    path = Path(path)
    kind = network_format(path)
    if kind == ".bif":
        return read_bif(path)
    if kind == ".uai":
        return read_uai(path)
    raise SpecError(
        f"network file {path}: unknown format {_format_suffix(path)!r} (expected .bif or .uai)"
    )


def load_network(name: str) -> FactorGraph:
    """A network shipped with ``pgm`` (one of :data:`NETWORKS`), read from its BIF file."""
    if name not in NETWORKS:
        raise SpecError(f"unknown network {name!r}; shipped networks: {', '.join(NETWORKS)}")
    text = resources.files("pgm").joinpath("data", f"{name}.bif").read_text(encoding="utf-8")
    return parse_bif(text, f"pgm/data/{name}.bif")
