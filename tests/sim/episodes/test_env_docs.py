"""docs/env.md: its Python blocks run, in order, in one namespace."""

from __future__ import annotations

from pathlib import Path

DOC = Path(__file__).resolve().parents[3] / "docs" / "env.md"


def test_env_page_blocks_run(run_doc_blocks):
    namespace = run_doc_blocks(DOC, min_blocks=5)
    assert namespace["result"].replans[1]["candidates"] >= 1
