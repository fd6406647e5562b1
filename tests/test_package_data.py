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
