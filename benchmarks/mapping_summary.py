"""What a GA mapping chose at each obstacle height, and whether the GA had stopped improving.

An analysis of mappings (issue 20 §2: where a goal is missed, say what limits it), from
the mapping CSV and its provenance alone (no simulation):

1. **Per E (m)**: the rows' fitness (mean and best over the five B levels' rows), the
   step height b (m) and body height h (m) the rows chose (their distribution; b's domain
   tops out at 0.20 m, h's at 0.24 m), and the share of rows at the top of each domain.
2. **The fitness plateau**: per combination, the best fitness of the last generation and
   its gain over the last five generations (0 = the search had stalled there); per E,
   how many combinations still improved in the last five.

    python benchmarks/mapping_summary.py training/data/mapping_range_proposed.csv \
        [training/data/mapping_proposed.csv ...] [--markdown]
"""

from __future__ import annotations

import argparse
import collections
import csv
import json
from pathlib import Path

import numpy as np

LAST_GENERATIONS = 5


def read_rows(path: Path) -> list[dict[str, float]]:
    with path.open() as f:
        return [
            {k: (float(v) if k != "formulation" else v) for k, v in row.items()}
            for row in csv.DictReader(f)
        ]


def by_environment(rows: list[dict]) -> dict[float, list[dict]]:
    groups: dict[float, list[dict]] = collections.defaultdict(list)
    for row in rows:
        groups[row["E"]].append(row)
    return dict(sorted(groups.items()))


def _shares(values: list[float]) -> str:
    counts = collections.Counter(values)
    return " ".join(f"{v:g}:{counts[v]}" for v in sorted(counts))


def plateau(provenance: dict) -> dict[float, tuple[int, int, float]]:
    """Per E: (combinations, combinations whose best rose in the last generations, the
    largest such rise)."""
    out: dict[float, list] = collections.defaultdict(lambda: [0, 0, 0.0])
    for key, best in provenance.get("best_per_generation", {}).items():
        e = float(key.split(",")[0].split("=")[1])
        gain = best[-1] - best[-1 - LAST_GENERATIONS] if len(best) > LAST_GENERATIONS else 0.0
        entry = out[e]
        entry[0] += 1
        entry[1] += int(gain > 1e-12)
        entry[2] = max(entry[2], gain)
    return {e: tuple(v) for e, v in sorted(out.items())}


def summarise(path: Path, markdown: bool) -> str:
    rows = read_rows(path)
    provenance_file = path.with_suffix(".provenance.json")
    provenance = json.loads(provenance_file.read_text()) if provenance_file.is_file() else {}
    domains = provenance.get("config", {}).get("domains", {})
    b_top = max(domains.get("b", [0.2]))
    h_top = max(domains.get("h", [0.24]))
    stalls = plateau(provenance)
    lines = [f"## {path} ({len(rows)} rows)", ""]
    header = (
        "| E (m) | rows | fitness mean | fitness best | b (m): rows | b at top | "
        "h (m): rows | h at top | combinations improving in the last "
        f"{LAST_GENERATIONS} generations |"
    )
    lines += [header, "|" + "---|" * 9]
    for e, group in by_environment(rows).items():
        fitness = np.array([r["fitness"] for r in group])
        b = [r["b"] for r in group]
        h = [r["h"] for r in group]
        combos, improving, gain = stalls.get(e, (0, 0, 0.0))
        stall = f"{improving} of {combos} (largest gain {gain:.3f})" if combos else "–"
        lines.append(
            f"| {e:g} | {len(group)} | {fitness.mean():.3f} | {fitness.max():.3f} | "
            f"{_shares(b)} | {np.mean(np.isclose(b, b_top)):.0%} | {_shares(h)} | "
            f"{np.mean(np.isclose(h, h_top)):.0%} | {stall} |"
        )
    text = "\n".join(lines) + "\n"
    return text if markdown else text.replace("| ", "").replace(" |", "  ")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mappings", nargs="+", type=Path)
    parser.add_argument("--markdown", action="store_true", help="Markdown tables")
    args = parser.parse_args(argv)
    for path in args.mappings:
        if not path.is_file():
            parser.error(f"mapping: no such file: {path}")
        print(summarise(path, args.markdown))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
