"""docs/ablation.md: its Python block runs, from the repository root, on committed records."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_ablation_page_block_runs(tmp_path, monkeypatch, run_doc_blocks):
    (tmp_path / "docs").symlink_to(ROOT / "docs")  # the committed records, read only
    monkeypatch.chdir(tmp_path)
    namespace = run_doc_blocks(ROOT / "docs" / "ablation.md", min_blocks=1)
    out = tmp_path / "results" / "ablation_paper_loop"
    assert sorted(p.name for p in out.iterdir()) == [
        "ablation.csv", "ablation.md", "ablation_replans.csv", "forest.png"
    ]  # fmt: skip
    flat = namespace["flat"]
    assert flat["pairs"] == 60 and flat["success_b"] > flat["success_a"]
    text = (ROOT / "docs" / "ablation.md").read_text(encoding="utf-8")
    # the page's measured row is what the block computes
    assert f"{100 * flat['success_a']:.0f} → {100 * flat['success_b']:.0f} %" in text
    assert f"+{100 * flat['success_diff']:.0f} [+{100 * flat['success_diff_low']:.0f}" in text
