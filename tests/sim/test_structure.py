"""sim/ keeps its shape (issue 11, docs/sim.md): short functions, grouped sub-packages.

* no function anywhere in sim/ is over 60 lines;
* sim/ holds no module of its own besides ``__init__.py``: every module lives in one of
  the sub-packages, so the folder shows the parts;
* the groups build on each other in one direction (world <- control <- episodes,
  world <- evaluation <- episodes), so none can be read only with a later one;
* each sub-package re-exports exactly the public names (``__all__``) of its modules.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

SIM = Path(__file__).resolve().parents[2] / "sim"
GROUPS = ("world", "control", "evaluation", "episodes")
# the groups of sim a group may import (besides itself)
MAY_IMPORT = {
    "world": set(),
    "control": {"world"},
    "evaluation": {"world"},
    "episodes": {"world", "control", "evaluation"},
}


def _modules(group: str) -> list[Path]:
    return sorted(p for p in (SIM / group).glob("*.py") if p.name != "__init__.py")


def test_no_function_in_sim_is_over_60_lines():
    files = sorted(SIM.rglob("*.py"))
    assert len(files) > len(GROUPS) + 1, files  # the scan sees the sub-packages' modules
    long = []
    for file in files:
        for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > 60:
                    long.append(f"{file.relative_to(SIM)}:{node.name} ({lines} lines)")
    assert not long, long


def test_sim_has_no_modules_outside_its_sub_packages():
    top = sorted(p.name for p in SIM.glob("*.py"))
    assert top == ["__init__.py"], f"sim/: modules belong in a sub-package, found {top}"
    packages = sorted(p.parent.name for p in SIM.glob("*/__init__.py"))
    assert packages == sorted(GROUPS), packages
    for group in GROUPS:
        assert not list((SIM / group).glob("*/*.py")), f"sim/{group}: one level only"


@pytest.mark.parametrize("group", GROUPS)
def test_groups_import_only_the_groups_below_them(group):
    wrong = []
    for file in _modules(group) + [SIM / group / "__init__.py"]:
        for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level:
                wrong.append(f"{file.name}: relative import (the rule reads absolute ones)")
                continue
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            for name in names:
                parts = name.split(".")
                if parts[0] != "sim":
                    continue
                target = parts[1] if len(parts) > 1 else None
                if target != group and target not in MAY_IMPORT[group]:
                    wrong.append(f"{file.name}: {name}")
    assert not wrong, f"sim.{group} may import only {sorted(MAY_IMPORT[group])}: {wrong}"


@pytest.mark.parametrize("group", GROUPS)
def test_each_sub_package_re_exports_its_modules_public_names(group):
    package = importlib.import_module(f"sim.{group}")
    expected = []
    for file in _modules(group):
        module = importlib.import_module(f"sim.{group}.{file.stem}")
        expected += list(module.__all__)
        for name in module.__all__:
            assert getattr(package, name) is getattr(module, name), f"sim.{group}.{name}"
    assert sorted(package.__all__) == sorted(expected)
    assert len(set(expected)) == len(expected), "a name is public in two modules of a group"


def test_sim_re_exports_resolve_to_the_sub_packages_objects():
    import sim

    for name in sim.__all__:
        owners = [g for g in GROUPS if name in importlib.import_module(f"sim.{g}").__all__]
        assert len(owners) == 1, (name, owners)
        assert getattr(sim, name) is getattr(importlib.import_module(f"sim.{owners[0]}"), name)
