"""The training mapping: the best GA individuals of every (E, B), as CSV with provenance."""

from __future__ import annotations

import csv
import io
import json
import math
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from training.ga import GAResult

__all__ = [
    "MAPPING_COLUMNS",
    "PARAMETER_COLUMNS",
    "mapping_rows",
    "write_mapping",
    "read_mapping",
    "mapping_path",
]

PARAMETER_COLUMNS: tuple[str, ...] = ("d", "k2", "k3", "k4", "k5", "k6", "a1", "a2", "b", "h")
#: Exactly the columns of SPEC §7 (radians, metres).
MAPPING_COLUMNS: tuple[str, ...] = ("formulation", "E", "B", *PARAMETER_COLUMNS, "fitness", "seed")


def mapping_path(formulation: str, data_dir: str | Path | None = None) -> Path:
    """``training/data/mapping_<formulation>.csv`` (or the same name under ``data_dir``)."""
    base = Path(data_dir) if data_dir is not None else Path(__file__).parent / "data"
    return base / f"mapping_{formulation}.csv"


def mapping_rows(result: GAResult) -> list[dict[str, Any]]:
    """The best ``rows_per_combination`` individuals of every combination, best first."""
    cfg = result.config
    rows = []
    for index, combo in enumerate(cfg.combinations):
        for params, outcome in result.top_individuals(combo):
            rows.append(
                {
                    "formulation": cfg.formulation,
                    "E": combo.environment_m,
                    "B": combo.curvature_per_m,
                    **{n: params[n] for n in PARAMETER_COLUMNS},
                    "fitness": outcome["fitness"],
                    "seed": cfg.terrain_seed(index),
                }
            )
    return rows


def _revision() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            timeout=10,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def write_mapping(
    rows: Sequence[Mapping[str, Any]],
    path: str | Path,
    provenance: Mapping[str, Any],
) -> tuple[Path, Path]:
    """Write the mapping CSV and ``<name>.provenance.json`` beside it; return both paths."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(MAPPING_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(
            {
                k: (f"{row[k]:.10g}" if isinstance(row[k], float) else row[k])
                for k in MAPPING_COLUMNS
            }
        )
    path.write_text(buf.getvalue())
    prov_path = path.with_suffix(".provenance.json")
    prov = {"revision": _revision(), "rows": len(rows), **provenance}
    prov_path.write_text(json.dumps(prov, indent=2, sort_keys=True) + "\n")
    return path, prov_path


def read_mapping(path: str | Path) -> list[dict[str, Any]]:
    """Read and validate a mapping CSV: exact columns, finite numbers."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"mapping file not found: {path} (make one with 'gaitgraph train ga')"
        )
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != MAPPING_COLUMNS:
            raise ValueError(
                f"{path}: header must be {','.join(MAPPING_COLUMNS)}, got "
                f"{','.join(reader.fieldnames or [])}"
            )
        rows = []
        for line, raw in enumerate(reader, start=2):
            row: dict[str, Any] = {"formulation": raw["formulation"]}
            for name in MAPPING_COLUMNS[1:]:
                try:
                    value = float(raw[name])
                except (TypeError, ValueError):
                    raise ValueError(
                        f"{path}:{line}: {name} is not a number: {raw[name]!r}"
                    ) from None
                if not math.isfinite(value):
                    raise ValueError(f"{path}:{line}: {name} must be finite, got {raw[name]!r}")
                row[name] = int(value) if name == "seed" else value
            rows.append(row)
    return rows
