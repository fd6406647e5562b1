"""The pretrained factor graphs that ship with the package, and how they are made.

``training/data/models/<name>.json`` + ``<name>.safetensors`` (pgm's save format) are the
output of :func:`fit_preset` on the shipped mappings (``gaitgraph train fit``).

============  ==================  =======================  ===================
name          preset              mapping                  CPG formulation
============  ==================  =======================  ===================
``fig5``      ``pgm.presets.fig5_graph``      ``mapping_proposed.csv``  proposed
``kent2021``  ``pgm.presets.kent2021_graph``  ``mapping_legacy.csv``    legacy
============  ==================  =======================  ===================
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from training.fit import (
    DEFAULT_WEIGHT_DECAY_GRID,
    FitConfig,
    fit_graph,
    heldout_report,
    select_weight_decays,
)
from training.mapping import mapping_path, read_mapping

__all__ = ["PRESETS", "Preset", "models_dir", "pretrained_path", "fit_preset", "load_pretrained"]


@dataclass(frozen=True)
class Preset:
    name: str
    formulation: str

    def factory(self, seed: int = 0) -> Callable[[], Any]:
        from cpg import DEFAULT_DOMAINS
        from pgm.presets import fig5_graph, kent2021_graph

        build = {"fig5": fig5_graph, "kent2021": kent2021_graph}[self.name]
        domains = {k: list(v) for k, v in DEFAULT_DOMAINS.items()}
        return lambda: build(domains, seed=seed)


PRESETS: Mapping[str, Preset] = MappingProxyType(
    {
        "fig5": Preset("fig5", "proposed"),
        "kent2021": Preset("kent2021", "legacy"),
    }
)


def models_dir() -> Path:
    return Path(__file__).parent / "data" / "models"


def pretrained_path(name: str, directory: str | Path | None = None) -> Path:
    """Spec file of a shipped model (it may not exist yet)."""
    if name not in PRESETS:
        raise ValueError(f"graph: unknown preset {name!r} (known: {', '.join(PRESETS)})")
    return (Path(directory) if directory else models_dir()) / f"{name}.json"


def load_pretrained(name: str, directory: str | Path | None = None):
    """The shipped trained graph ``name``, or ``None`` when no trained weights exist."""
    from pgm.spec import load_graph

    path = pretrained_path(name, directory)
    if not path.is_file():
        return None
    return load_graph(path)


def _display_path(path: Path) -> str:
    """``path`` relative to the repository when it lies inside it (no machine paths in
    the shipped provenance), else as given."""
    root = Path(__file__).resolve().parent.parent
    try:
        return str(Path(path).resolve().relative_to(root))
    except ValueError:
        return str(path)


def fit_preset(
    name: str,
    mapping_file: str | Path | None = None,
    out_dir: str | Path | None = None,
    config: FitConfig = FitConfig(),
    weight_decay_grid: Sequence[float] | None = DEFAULT_WEIGHT_DECAY_GRID,
    formulation: str | None = None,
    stem: str | None = None,
    batched: bool = True,
) -> dict[str, Any]:
    """Held-out report, then train on all rows and save spec + safetensors; return a summary.

    The files are ``<stem>.json``, ``.safetensors`` and ``.fit.json`` in ``out_dir``
    (``stem`` default: the preset's name; another keeps the shipped model beside it,
    e.g. ``fig5_range`` fitted on the benchmark-range mapping).

    ``formulation`` is the CPG formulation whose mapping the graph is fitted on (default:
    the preset's own); another one is an ablation (e.g. fig5's structure fitted on the
    legacy mapping, to run the proposed controller on the legacy CPG).

    Each factor's weight decay is chosen by cross-validation over ``weight_decay_grid``
    on all rows (the held-out report repeats the choice on its training split alone);
    ``weight_decay_grid=None`` uses ``config.weight_decay`` for every factor.
    ``batched=False`` trains the cross-validation's networks one by one instead of as
    one stack per factor (:func:`training.fit.select_weight_decays`; same result up to
    float rounding, several times the CPU).
    """
    from pgm.spec import save_graph

    spec_path = pretrained_path(name, out_dir)
    if stem is not None:
        if not stem or Path(stem).name != stem or stem.startswith("."):
            raise ValueError(f"name: expected a file stem without a folder, got {stem!r}")
        spec_path = spec_path.with_name(f"{stem}.json")
    preset = PRESETS[name]
    formulation = formulation or preset.formulation
    mapping_file = Path(mapping_file) if mapping_file else mapping_path(formulation)
    rows = read_mapping(mapping_file)
    wrong = {r["formulation"] for r in rows} - {formulation}
    if wrong:
        raise ValueError(
            f"{mapping_file}: {name} is trained on the {formulation} mapping here, "
            f"found rows of {sorted(wrong)}"
        )
    factory = preset.factory(seed=config.seed)
    report = heldout_report(factory, rows, config, weight_decay_grid, batched)
    selection = (
        select_weight_decays(factory, rows, weight_decay_grid, config, batched)
        if weight_decay_grid
        else None
    )
    graph = factory()
    train_ll = fit_graph(graph, rows, config, selection.chosen if selection else None)
    spec_path.parent.mkdir(parents=True, exist_ok=True)
    weights = save_graph(graph, spec_path)
    summary = {
        "graph": name,
        "mapping": _display_path(mapping_file),
        "formulation": formulation,
        "rows": len(rows),
        # the controllers clip their contexts to this (sim.control.trained_context_range)
        "context_range": {
            c: [min(float(r[c]) for r in rows), max(float(r[c]) for r in rows)]
            for c in graph.contexts
        },
        "spec": _display_path(spec_path),
        "weights": _display_path(Path(weights)),
        "config": config.__dict__,
        "weight_decay_selection": selection.as_dict() if selection else None,
        "cross_validation": "batched" if batched else "sequential",
        "heldout": report.as_dict(),
        "train_loglik_all_rows": train_ll,
    }
    spec_path.with_suffix(".fit.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
