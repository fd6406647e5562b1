"""Where a comparison of success rates changes with the success rule (SPEC §6.12).

For every cell and every pair of controllers in it, the verdict under a rule is one of

* ``A > B`` / ``A < B``: the Wilson 95 % intervals do not overlap (ordered by rate);
* ``A ≈ B``: they overlap (touching counts as overlapping).

:func:`verdict_changes` lists the (cell, pair) whose verdict is not the same under
every rule, with each rule's rates and intervals, for the results page;
:func:`verdict_changes_markdown` renders that list as a table.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

__all__ = ["verdict", "verdict_changes", "verdict_changes_markdown"]


def verdict(a: Sequence[float], b: Sequence[float]) -> str:
    """``>``, ``<`` or ``≈`` for two (rate, low, high) intervals of A and B."""
    if a[1] > b[2]:
        return ">"
    if a[2] < b[1]:
        return "<"
    return "≈"


def verdict_changes(entries: Sequence[Mapping], rules: Sequence[str]) -> list[dict]:
    """``entries``: dicts with ``cell`` (a label), ``controller`` and ``success``
    ({rule: (rate, low, high)} for each of ``rules``). Returns, in the entries' order, one
    dict per (cell, controller pair) whose verdict differs between rules: ``cell``, ``a``,
    ``b``, ``verdicts`` {rule: ``>``/``<``/``≈``} and ``success`` {rule: (interval a,
    interval b)}."""
    cells: dict[str, list[Mapping]] = {}
    for entry in entries:
        cells.setdefault(str(entry["cell"]), []).append(entry)
    out = []
    for cell, group in cells.items():
        for a, b in itertools.combinations(group, 2):
            verdicts = {rule: verdict(a["success"][rule], b["success"][rule]) for rule in rules}
            if len(set(verdicts.values())) > 1:
                out.append(
                    {
                        "cell": cell,
                        "a": a["controller"],
                        "b": b["controller"],
                        "verdicts": verdicts,
                        "success": {
                            rule: (tuple(a["success"][rule]), tuple(b["success"][rule]))
                            for rule in rules
                        },
                    }
                )
    return out


def _pct(interval: Sequence[float]) -> str:
    rate, low, high = interval
    return f"{100 * rate:.0f} % [{100 * low:.0f}, {100 * high:.0f}]"


def verdict_changes_markdown(
    changes: Sequence[Mapping], rules: Sequence[str], labels: Mapping[str, str] | None = None
) -> str:
    """A Markdown table of :func:`verdict_changes` (one row per cell and pair; a line
    saying so when there is none)."""
    labels = labels or {}
    if not changes:
        return "No verdict changes with the success rule.\n"
    head = ["cell", "A", "B"] + [f"{labels.get(r, r)}: A vs B" for r in rules]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in changes:
        cells = [c["cell"], c["a"], c["b"]]
        for rule in rules:
            ia, ib = c["success"][rule]
            cells.append(f"{_pct(ia)} {c['verdicts'][rule]} {_pct(ib)}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
