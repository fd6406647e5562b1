"""The ``[ablation]`` table of a config (``configs/ablation.toml``, SPEC §6.13).

.. code-block:: toml

    [[ablation.comparisons]]
    effect = "s(P) scoring"          # what is measured (a row of the forest plot)
    family = "leave-one-out"         # grouping in the report
    reference = "proposed"           # variant A
    variant = "proposed_no_sp"       # variant B; effect = B - A

``reference`` and ``variant`` name controller variants (the records' ``controller``
field). Every key is required and a non-empty string; unknown keys, a comparison of a
variant with itself and the same (reference, variant) twice are refused, naming the
comparison, since a duplicate would be one test counted twice in Holm's family.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = ["ABLATION_KEYS", "COMPARISON_KEYS", "Comparison", "parse_ablation"]

#: keys of the ``[ablation]`` table
ABLATION_KEYS = ("comparisons",)
#: keys of one ``[[ablation.comparisons]]`` entry
COMPARISON_KEYS = ("effect", "family", "reference", "variant")


@dataclass(frozen=True)
class Comparison:
    """One paired comparison: the effect of going from ``reference`` (A) to ``variant``
    (B), reported as B − A, in the report group ``family``."""

    effect: str
    family: str
    reference: str
    variant: str


def _comparison(entry, where: str) -> Comparison:
    if not isinstance(entry, Mapping):
        raise ValueError(f"{where}: expected a table with keys {', '.join(COMPARISON_KEYS)}")
    unknown = sorted(set(entry) - set(COMPARISON_KEYS))
    if unknown:
        raise ValueError(
            f"{where}: unknown key {unknown[0]!r}; known: {', '.join(COMPARISON_KEYS)}"
        )
    for key in COMPARISON_KEYS:
        value = entry.get(key)
        if not isinstance(value, str) or not value.strip():
            raise ValueError(f"{where}.{key}: expected a non-empty string, got {value!r}")
    comparison = Comparison(**{k: entry[k].strip() for k in COMPARISON_KEYS})
    if comparison.reference == comparison.variant:
        raise ValueError(
            f"{where}: reference and variant are both {comparison.variant!r}; "
            "expected two different variants"
        )
    return comparison


def parse_ablation(table: Mapping, where: str = "[ablation]") -> tuple[Comparison, ...]:
    """The comparisons of an ``[ablation]`` table, in file order; ValueError naming the
    entry and key for anything malformed."""
    if not isinstance(table, Mapping):
        raise ValueError(f"{where}: expected a table")
    unknown = sorted(set(table) - set(ABLATION_KEYS))
    if unknown:
        raise ValueError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(ABLATION_KEYS)}")
    entries = table.get("comparisons")
    if not isinstance(entries, Sequence) or isinstance(entries, str) or not entries:
        raise ValueError(
            f"{where}.comparisons: expected one or more [[ablation.comparisons]] tables"
        )
    comparisons: list[Comparison] = []
    seen: dict[tuple[str, str], int] = {}
    for i, entry in enumerate(entries):
        here = f"{where}.comparisons[{i}]"
        comparison = _comparison(entry, here)
        pair = (comparison.reference, comparison.variant)
        if pair in seen:
            raise ValueError(
                f"{here}: compares {pair[1]!r} with {pair[0]!r} again "
                f"(as {where}.comparisons[{seen[pair]}])"
            )
        seen[pair] = i
        comparisons.append(comparison)
    return tuple(comparisons)
