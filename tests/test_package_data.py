"""Every data file the packages read ships in a non-editable install (pyproject's globs)."""

from __future__ import annotations

import fnmatch
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DATA = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
    "package-data"
]


@pytest.mark.parametrize("package", sorted(PACKAGE_DATA))
def test_every_data_file_is_matched_by_a_package_data_glob(package):
    data = ROOT / package / "data"
    files = [p.relative_to(ROOT / package).as_posix() for p in data.rglob("*") if p.is_file()]
    assert files, f"{package}/data is empty"
    # setuptools' globs do not cross "/" the way fnmatch's "*" does: compare segment counts
    unmatched = [
        f
        for f in files
        if not any(
            fnmatch.fnmatch(f, g) and f.count("/") == g.count("/") for g in PACKAGE_DATA[package]
        )
    ]
    assert not unmatched, f"{package}: not in [tool.setuptools.package-data]: {unmatched}"


def test_every_package_folder_is_listed_for_the_wheel():
    # [tool.setuptools] packages is an explicit list: a sub-package missing from it would be
    # left out of a non-editable install while the editable checkout still imports it
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    roots = {name.split(".")[0] for name in listed}
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for root in roots
        for init in (ROOT / root).rglob("__init__.py")
    }
    data_folders = {name for name in listed if name.split(".")[-1] in ("data", "models")}
    assert all((ROOT / name.replace(".", "/")).is_dir() for name in data_folders)
    listed -= data_folders  # folders of package data, listed so setuptools ships them quietly
    assert found == listed, (
        f"not listed: {sorted(found - listed)}; listed, no folder: {sorted(listed - found)}"
    )
