"""The ablation's paired comparisons, from ``episodes.jsonl`` records alone (SPEC §6.13).

Each comparison (:class:`~gaitgraph.ablation_config.Comparison`) pairs the episodes of
its reference A and its variant B by (path, terrain, condition, seed) — the design runs
every variant on the same seeds and terrains — and reports B − A per cell:

* ``ablation.csv`` — one row per comparison × terrain, pooled over the paths
  (``path = "all"``), and per comparison × terrain × path: the paired n, the success
  of A and B, Δ success with Newcombe's paired 95 % interval and McNemar's exact p; for
  crosstrack (m) and cost of transport the pairs where both are defined, the means, Δ
  mean with a paired-bootstrap 95 % interval and the sign-flip p; every p also Holm-
  adjusted, with the family it was adjusted in (``holm_family``).
* ``ablation.md`` — the pooled rows, one table per comparison ``family``, and a table
  per filtering variant and terrain of what the convergence filter and s(P) did at the
  replans (:mod:`sim.evaluation.choices`).
* ``ablation_replans.csv`` — that replan table, also per path.
* ``forest.png`` — one panel per metric (Δ success, Δ crosstrack, Δ cost of transport),
  a row per comparison, a marker per terrain with its 95 % interval (filled where the
  adjusted p < 0.05), a vertical line at 0.

**Holm families.** The pooled rows form the primary family: every comparison × terrain ×
metric (success, crosstrack, cost of transport) test that has pairs (``holm_scope =
"all"``, the default; ``"family"`` makes each comparison ``family`` its own). The
per-path rows are a second, separate family (``per-path``), for looking closer, not for
the verdict.
A result is marked significant only where its adjusted p < 0.05. The statistics are
those of :mod:`sim.evaluation.paired`, seeded by the pair keys, so the same records give
the same numbers in every table.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from gaitgraph.ablation_config import Comparison
from gaitgraph.ablation_forest import plot_forest

__all__ = [
    "ALPHA",
    "HOLM_SCOPES",
    "METRICS",
    "ablation_csv",
    "ablation_markdown",
    "choice_rows",
    "comparison_rows",
    "pair_records",
    "replans_csv",
    "write_ablation",
]

#: significance level of the Holm-adjusted p-values
ALPHA = 0.05
#: what one Holm family is (:func:`comparison_rows`)
HOLM_SCOPES = ("all", "family")
#: continuous metrics compared on pairs: record key -> (short name, heading, unit)
METRICS = {
    "crosstrack_mean_m": ("crosstrack", "crosstrack", "m"),
    "cost_of_transport": ("cot", "cost of transport", ""),
}
_TESTS = ("success", *(short for short, _, _ in METRICS.values()))
_POOLED, _PER_PATH = "pooled", "per-path"


def _key(record: Mapping) -> tuple[str, str, str, int]:
    return (
        str(record["path"]),
        str(record["terrain"]),
        str(record.get("condition", "none")),
        int(record["seed"]),
    )


def _ordered(values) -> list:
    return list(dict.fromkeys(values))


def _by_variant(
    records: Sequence[Mapping], success_field: str = "success"
) -> dict[str, dict[tuple, Mapping]]:
    out: dict[str, dict[tuple, Mapping]] = {}
    for i, record in enumerate(records):
        for field in ("controller", "path", "terrain", "seed", success_field):
            if field not in record:
                raise ValueError(f"records[{i}]: missing field {field!r}")
        episodes = out.setdefault(str(record["controller"]), {})
        key = _key(record)
        if key in episodes:
            raise ValueError(
                f"records[{i}]: a second episode of controller {record['controller']!r} with "
                f"path, terrain, condition, seed = {key}; expected one per key"
            )
        episodes[key] = record
    return out


def _check(comparisons: Sequence[Comparison], variants: Mapping[str, dict]) -> None:
    for i, comparison in enumerate(comparisons):
        if not isinstance(comparison, Comparison):
            raise ValueError(f"comparisons[{i}]: expected a Comparison, got {comparison!r}")
        for field in ("reference", "variant"):
            name = getattr(comparison, field)
            if name not in variants:
                raise ValueError(
                    f"comparisons[{i}].{field}: no episode records of controller {name!r}; "
                    f"the records have {sorted(variants)}"
                )


def pair_records(records: Sequence[Mapping], reference: str, variant: str) -> list[tuple]:
    """[(key, record of A, record of B)] for every (path, terrain, condition, seed) that
    both variants ran, sorted by key."""
    variants = _by_variant(records)
    a, b = variants.get(reference, {}), variants.get(variant, {})
    return [(k, a[k], b[k]) for k in sorted(set(a) & set(b))]


def _cells(records: Sequence[Mapping]) -> list[tuple[str, str]]:
    """(terrain, path) cells in record order: each terrain pooled (``"all"``), then per path."""
    terrains = _ordered(str(r["terrain"]) for r in records)
    paths = _ordered(str(r["path"]) for r in records)
    return [(t, p) for t in terrains for p in ("all", *paths)]


def _in_cell(path: str, terrain: str, cell: tuple[str, str]) -> bool:
    return terrain == cell[0] and cell[1] in ("all", path)


def _finite(value) -> float | None:
    if value is None or isinstance(value, bool):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _metric(pairs, metric: str, short: str, resamples: int) -> dict:
    from sim.evaluation.paired import pair_seed, paired_metric

    values = [(k, _finite(a.get(metric)), _finite(b.get(metric))) for k, a, b in pairs]
    defined = [v for v in values if v[1] is not None and v[2] is not None]
    seed = pair_seed(k for k, _, _ in defined)  # the pairs used: the same in every table
    result = paired_metric([v[1] for v in defined], [v[2] for v in defined], seed,
                           resamples=resamples)  # fmt: skip
    est, low, high = result.difference
    return {f"{short}_n": result.n, f"{short}_a": result.mean_a, f"{short}_b": result.mean_b,
            f"{short}_diff": est, f"{short}_diff_low": low, f"{short}_diff_high": high,
            f"{short}_p": result.p_value}  # fmt: skip


def _row(comparison: Comparison, cell: tuple[str, str], pairs, unpaired: int, options: dict):
    from sim.evaluation.paired import paired_success

    field = options["success_field"]
    success = paired_success([a[field] for _, a, _ in pairs],
                             [b[field] for _, _, b in pairs])  # fmt: skip
    est, low, high = success.difference
    row: dict = {
        "family": comparison.family,
        "effect": comparison.effect,
        "reference": comparison.reference,
        "variant": comparison.variant,
        "terrain": cell[0],
        "path": cell[1],
        "pairs": len(pairs),
        "unpaired": unpaired,
        "success_field": field,
        "success_a": success.rate_a,
        "success_b": success.rate_b,
        "only_a": success.only_a,
        "only_b": success.only_b,
        "success_diff": est,
        "success_diff_low": low,
        "success_diff_high": high,
        "success_p": success.p_value,
    }
    for metric, (short, _, _) in METRICS.items():
        row.update(_metric(pairs, metric, short, options["resamples"]))
    return row


def _adjust(rows: list[dict], family: str) -> None:
    from sim.evaluation.paired import holm

    p = [row[f"{test}_p"] for row in rows for test in _TESTS]
    adjusted = holm(p) if p else np.zeros(0)
    m = int(np.isfinite(np.asarray(p, dtype=float)).sum()) if p else 0
    for i, row in enumerate(rows):
        row["holm_family"], row["holm_m"] = family, m
        for j, test in enumerate(_TESTS):
            value = float(adjusted[i * len(_TESTS) + j])
            row[f"{test}_p_holm"] = value
            row[f"{test}_significant"] = bool(math.isfinite(value) and value < ALPHA)


def comparison_rows(
    records: Sequence[Mapping],
    comparisons: Sequence[Comparison],
    resamples: int = 10_000,
    holm_scope: str = "all",
    success_field: str = "success",
) -> list[dict]:
    """The rows of ``ablation.csv`` (module docstring): pooled rows (``path = "all"``) in
    comparison × terrain order, then the per-path rows; cells without pairs are left out.

    ``holm_scope``: ``"all"`` (default) adjusts the pooled rows' p-values as one family,
    every comparison × terrain × metric; ``"family"`` adjusts each comparison ``family``
    (a report group) on its own. The per-path rows are always a separate family.
    ``success_field``: the record field (a bool) success is read from, e.g. one of the
    alternative success rules.
    """
    if holm_scope not in HOLM_SCOPES:
        raise ValueError(f"holm_scope: expected one of {HOLM_SCOPES}, got {holm_scope!r}")
    variants = _by_variant(records, success_field)
    _check(comparisons, variants)
    options = {"resamples": resamples, "success_field": success_field}
    pooled, per_path = [], []
    for comparison in comparisons:
        a, b = variants[comparison.reference], variants[comparison.variant]
        for cell in _cells(records):
            keys_a = {k for k in a if _in_cell(k[0], k[1], cell)}
            keys_b = {k for k in b if _in_cell(k[0], k[1], cell)}
            pairs = [(k, a[k], b[k]) for k in sorted(keys_a & keys_b)]
            if pairs:
                row = _row(comparison, cell, pairs, len(keys_a ^ keys_b), options)
                (pooled if cell[1] == "all" else per_path).append(row)
    for rows, name in ((pooled, _POOLED), (per_path, _PER_PATH)):
        if holm_scope == "all":
            _adjust(rows, name)
            continue
        for family in _ordered(r["family"] for r in rows):
            _adjust([r for r in rows if r["family"] == family], f"{name}: {family}")
    return pooled + per_path


def choice_rows(records: Sequence[Mapping], time_weight: float = 0.1) -> list[dict]:
    """Per filtering variant × terrain (``path = "all"``) and × path: replans, those that
    scored candidates, and the fractions of those that dropped a candidate, had the choice
    changed by the filter, by s(P), or kept the last parameters. Variants that scored no
    candidate at all (no filter) are left out."""
    from sim.evaluation.choices import choice_counts

    rows = []
    for variant in _ordered(str(r["controller"]) for r in records):
        mine = [r for r in records if str(r["controller"]) == variant]
        if choice_counts(mine, time_weight).scored == 0:
            continue
        for cell in _cells(records):
            episodes = [r for r in mine if _in_cell(str(r["path"]), str(r["terrain"]), cell)]
            if not episodes:
                continue
            counts = choice_counts(episodes, time_weight)
            row = {"variant": variant, "terrain": cell[0], "path": cell[1],
                   "episodes": len(episodes), "replans": counts.replans,
                   "scored": counts.scored}  # fmt: skip
            for name in ("dropped", "filter_changed", "sp_changed", "no_survivor"):
                row[name] = getattr(counts, name)
                row[f"{name}_fraction"] = counts.fraction(name)
            rows.append(row)
    return rows


def _csv_text(value) -> object:
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else ""  # NaN: an empty field
    return value


def _csv(rows: Sequence[dict]) -> str:
    if not rows:
        return ""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_text(v) for k, v in row.items()})
    return buf.getvalue()


def ablation_csv(rows: Sequence[dict]) -> str:
    """``ablation.csv`` from :func:`comparison_rows` (NaN written as an empty field)."""
    return _csv(rows)


def replans_csv(rows: Sequence[dict]) -> str:
    """``ablation_replans.csv`` from :func:`choice_rows`."""
    return _csv(rows)


def _p(value: float, significant: bool) -> str:
    if not math.isfinite(value):
        return "–"
    text = "< 0.001" if value < 0.001 else f"{value:.3f}"
    return f"**{text}**" if significant else text


def _diff(row: dict, short: str, scale: float, digits: int) -> str:
    est, low, high = (row[f"{short}_diff{s}"] * scale for s in ("", "_low", "_high"))
    if not math.isfinite(est):
        return "–"
    return f"{est:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"


def _comparison_table(rows: Sequence[dict]) -> list[str]:
    lines = [
        "| effect (B − A) | terrain | pairs | success A → B | Δ success pp [95 %] | "
        "McNemar p | adj. p | Δ crosstrack m [95 %] | adj. p | Δ CoT [95 %] | adj. p |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        name = f"{r['effect']}: {r['variant']} − {r['reference']}"
        success = f"{100 * r['success_a']:.0f} → {100 * r['success_b']:.0f} %"
        cells = [
            name,
            r["terrain"],
            str(r["pairs"]),
            success,
            _diff(r, "success", 100.0, 0),
            _p(r["success_p"], False),
            _p(r["success_p_holm"], r["success_significant"]),
            _diff(r, "crosstrack", 1.0, 3),
            _p(r["crosstrack_p_holm"], r["crosstrack_significant"]),
            _diff(r, "cot", 1.0, 3),
            _p(r["cot_p_holm"], r["cot_significant"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _pct(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{100 * value:.1f} %"


def _choice_table(rows: Sequence[dict]) -> list[str]:
    lines = [
        "| variant | terrain | episodes | scored replans | dropped a candidate | "
        "filter changed the choice | s(P) changed the choice | no survivor |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [r["variant"], r["terrain"], str(r["episodes"]), str(r["scored"])]
        for name in ("dropped", "filter_changed", "sp_changed", "no_survivor"):
            cells.append(f"{r[name]} ({_pct(r[f'{name}_fraction'])})")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _family_note(pooled: Sequence[dict]) -> str:
    families = _ordered((r["holm_family"], r["holm_m"]) for r in pooled)
    if families == [(_POOLED, families[0][1])]:
        return (
            f"Holm's correction over the whole family of m = {families[0][1]} tests (every "
            "comparison × terrain × metric above)"
        )
    each = ", ".join(f"{name.split(': ', 1)[-1]}: m = {m}" for name, m in families)
    return f"Holm's correction within each comparison family ({each})"


def ablation_markdown(rows: Sequence[dict], choices: Sequence[dict]) -> str:
    """``ablation.md`` from :func:`comparison_rows` and :func:`choice_rows`."""
    pooled = [r for r in rows if r["path"] == "all"]
    lines = ["# Ablation: paired comparisons", ""]
    for family in _ordered(r["family"] for r in pooled):
        lines += [
            f"## {family}",
            "",
            *_comparison_table([r for r in pooled if r["family"] == family]),
            "",
        ]
    fields = ", ".join(f"`{f}`" for f in _ordered(r["success_field"] for r in pooled))
    lines += [
        f"Success: the records' {fields or '`success`'} field. "
        "Each effect is B − A on the episodes both variants ran with the same path, terrain "
        "and seed (pooled over the paths; per path in `ablation.csv`). Δ success: difference "
        "of the paired proportions with Newcombe's paired 95 % interval, p by McNemar's exact "
        "test. Δ crosstrack (m) and Δ cost of transport: mean paired difference over the "
        "pairs where both are defined, paired-bootstrap 95 % interval, p by a paired "
        f"sign-flip test. adj. p: {_family_note(pooled) if pooled else 'no tests'}; **bold** "
        f"= adjusted p < {ALPHA}, the only results called significant. The intervals are "
        "not adjusted.",
        "",
    ]
    pooled_choices = [r for r in choices if r["path"] == "all"]
    if pooled_choices:
        lines += [
            "## What the filter and s(P) did at the replans",
            "",
            *_choice_table(pooled_choices),
            "",
        ]
        lines += [
            "Scored replans: those where the controller scored candidates. Dropped: the "
            "convergence filter removed at least one (survivors < candidates). Filter changed "
            "the choice: the most probable survivor is not the most probable candidate. s(P) "
            "changed the choice: the executed candidate is not the most probable survivor. No "
            "survivor: every candidate was dropped and the last parameters were kept.",
            "",
        ]
    return "\n".join(lines)


def write_ablation(
    records: Sequence[Mapping],
    comparisons: Sequence[Comparison],
    out_dir: str | Path,
    *,
    resamples: int = 10_000,
    time_weight: float = 0.1,
    mass_kg: float | None = None,
    holm_scope: str = "all",
    success_field: str = "success",
) -> list[Path]:
    """Write ``ablation.md``, ``ablation.csv``, ``ablation_replans.csv`` and ``forest.png``
    into ``out_dir``; return the files.

    ``resamples``: bootstrap resamples per interval; ``holm_scope`` and
    ``success_field``: see :func:`comparison_rows`; ``time_weight``: the s(P) weight w_t
    assumed for replans that do not record ``sp_changed`` (:mod:`sim.evaluation.choices`);
    ``mass_kg``: when given, derived metrics missing from old records (cost of transport)
    are computed first (:func:`gaitgraph.benchmark_report.add_metrics`)."""
    if mass_kg is not None:
        from gaitgraph.benchmark_report import add_metrics

        records = [add_metrics(dict(r), mass_kg) for r in records]
    rows = comparison_rows(records, comparisons, resamples, holm_scope, success_field)
    choices = choice_rows(records, time_weight)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / n for n in ("ablation.md", "ablation.csv", "ablation_replans.csv", "forest.png")]
    files[0].write_text(ablation_markdown(rows, choices))
    files[1].write_text(ablation_csv(rows))
    files[2].write_text(replans_csv(choices))
    plot_forest(rows, files[3])
    return files
