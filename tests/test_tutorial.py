"""docs/tutorial.md: its Python blocks run, in order, in one namespace."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"


def _python_blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", DOC.read_text(encoding="utf-8"), re.S | re.M)


def test_tutorial_blocks_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = _python_blocks()
    assert len(blocks) >= 5
    namespace: dict = {"__name__": "docs_tutorial"}
    for i, block in enumerate(blocks):
        try:
            exec(compile(block, f"docs/tutorial.md python block {i + 1}", "exec"), namespace)
        except Exception as exc:  # re-raised with the block's number
            pytest.fail(f"docs/tutorial.md python block {i + 1} failed: {exc!r}")
    assert (tmp_path / "my_path.csv").is_file()
    assert (tmp_path / "independent.safetensors").is_file()
    assert namespace["result"].replans and namespace["mine_result"].replans
