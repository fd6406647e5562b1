"""Short GIFs of one success and one failure per key cell and controller of a results folder.

The episodes are chosen by a fixed rule, not by looking at them: in each (terrain cell,
controller), the records sorted by (seed, path); the first success and the first failure
under the primary rule (none when the cell has none). Each is re-run from the plan of
the evaluation that wrote the folder — its ``--config`` and the ``--controllers`` /
``--graph`` of the command in ``settings.json`` (or given here) — after checking that
the re-planned episode's settings are the folder's (``settings.json``), and rendered
with the headless TinyRenderer (:func:`sim.episodes.render.render_episode`). The
re-run must reproduce its record: the same success and failure reason and the same
final base position (to 1 mm); a GIF whose episode does not is reported and kept out of
the index.

Key cells (those the folder has): the paper's terrain (``ramp_along_path@0.10`` in the
benchmark, ``nonflat`` in the paper protocol), ``ramp_along_path@0.20`` and
``boards@0.15``. GIFs are small: frames of ``--width`` x ``--height`` px taken every
1 / ``--fps`` simulated seconds, played ``--speedup`` times faster than real time, and
thinned (every second frame dropped, playing as fast) until the file is at most
``--max-bytes`` (1 MB). ``OUT/index.md`` lists each GIF with its episode, outcome,
size and the wall time it took.

    python benchmarks/make_videos.py results/benchmark --out docs/videos/benchmark
    python benchmarks/make_videos.py results/paper --out docs/videos/paper --cells nonflat
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

KEY_CELLS = ("ramp_along_path@0.10", "nonflat", "ramp_along_path@0.20", "boards@0.15")


def _command_options(manifest: dict) -> dict:
    """--config, --controllers and --graph of the command that wrote the folder."""
    command = list(manifest.get("command") or [])
    out: dict = {"graphs": {}}
    for i, word in enumerate(command[:-1]):
        value = command[i + 1]
        if word == "--config":
            out["config"] = value
        elif word == "--controllers":
            out["controllers"] = tuple(value.split(","))
        elif word == "--graph":
            controller, _, file = value.partition("=")
            out["graphs"][controller] = file
    return out


def choose(records: list[dict], cells, controllers=None) -> list[tuple[dict, str]]:
    """(record, "success"|"failure") per (cell, controller): the first of each by (seed,
    path) — the fixed rule of the module docstring."""
    chosen = []
    for cell in cells:
        names = dict.fromkeys(r["controller"] for r in records if r["terrain"] == cell)
        for controller in controllers or names:
            recs = sorted(
                (r for r in records if r["terrain"] == cell and r["controller"] == controller),
                key=lambda r: (int(r["seed"]), str(r["path"])),
            )
            for outcome, want in (("success", True), ("failure", False)):
                first = next((r for r in recs if bool(r["success"]) is want), None)
                if first is not None:
                    chosen.append((first, outcome))
    return chosen


def _check_settings(planned, manifest: dict) -> list[str]:
    """Settings of ``planned`` that differ from the folder's manifest (name: old -> new)."""
    from gaitgraph.protocol import result_settings

    old = manifest.get("settings", {})
    new = result_settings([planned])
    return [f"{k}: {old[k]!r} -> {v!r}" for k, v in new.items() if k in old and old[k] != v]


def _write_small_gif(frames: list[np.ndarray], out: Path, fps: float, max_bytes: int) -> int:
    """Write ``frames`` playing at ``fps``; drop every second frame (playing as fast, so
    the clip is shorter in time, the same speed-up) until the file fits. Returns bytes."""
    import imageio.v2 as imageio

    while True:
        imageio.mimsave(out, frames, duration=1.0 / fps, loop=0)
        size = out.stat().st_size
        if size <= max_bytes or len(frames) < 4:
            return size
        frames = frames[::2]
        fps = fps / 2  # every second frame: the same simulated seconds per played second


def render_one(record, outcome, planned, out_dir: Path, args) -> dict:
    import imageio.v2 as imageio

    from sim.episodes.render import RenderSettings, render_episode

    name = f"{record['terrain']}_{record['controller']}_{outcome}".replace("@", "_at_")
    gif = out_dir / f"{name}.gif"
    raw = out_dir / f".{name}.raw.gif"
    started = time.perf_counter()
    result = render_episode(planned.config, raw, RenderSettings(args.width, args.height, args.fps))
    wall = time.perf_counter() - started
    frames = [np.asarray(f)[..., :3] for f in imageio.mimread(raw, memtest=False)]
    os.remove(raw)
    size = _write_small_gif(frames, gif, args.fps * args.speedup, args.max_bytes)
    end_new = np.asarray(result.trajectory[-1][1:3], dtype=float)
    end_old = np.asarray(record["trajectory"][-1][1:3], dtype=float)
    reproduced = (
        bool(result.success) == bool(record["success"])
        and result.failure_reason == record.get("failure_reason")
        and float(np.max(np.abs(end_new - end_old))) <= 1e-3
    )
    return {
        "gif": gif.name,
        "record": record,
        "outcome": outcome,
        "reproduced": reproduced,
        "rerun_success": bool(result.success),
        "rerun_failure_reason": result.failure_reason,
        "end_offset_m": float(np.hypot(*(end_new - end_old))),
        "bytes": size,
        "wall_s": wall,
        "sim_s": float(result.trajectory[-1][0]),
    }


def main() -> int:
    from gaitgraph.episode_store import read_manifest, read_records
    from gaitgraph.protocol import EvaluationSettings, episode_key, plan_episodes, read_config

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", help="results folder (episodes.jsonl[.gz], settings.json)")
    parser.add_argument("--out", required=True, help="folder for the GIFs and index.md")
    parser.add_argument("--config", default=None, help="default: the one in settings.json")
    parser.add_argument("--cells", default=None, help="comma list; default: the key cells")
    parser.add_argument("--controllers", default=None, help="comma list; default: all")
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--height", type=int, default=120)
    parser.add_argument("--fps", type=float, default=4.0, help="frames per simulated s")
    parser.add_argument("--speedup", type=float, default=4.0, help="playback vs real time")
    parser.add_argument("--max-bytes", type=int, default=1_000_000)
    parser.add_argument("--limit", type=int, default=None, help="render at most N GIFs")
    args = parser.parse_args()

    manifest = read_manifest(args.results)
    if manifest is None:
        parser.error(f"{args.results}: no settings.json; the episodes cannot be re-planned")
    options = _command_options(manifest)
    config = args.config or options.get("config")
    if config is None:
        parser.error("--config: settings.json's command names none; give it")
    records = read_records(args.results)
    present = dict.fromkeys(r["terrain"] for r in records)
    cells = args.cells.split(",") if args.cells else [c for c in KEY_CELLS if c in present]
    controllers = args.controllers.split(",") if args.controllers else None
    chosen = choose(records, cells, controllers)[: args.limit]
    table = read_config(config)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows, bad = [], 0
    for record, outcome in chosen:
        settings = EvaluationSettings.from_table(
            table, controllers=(record["controller"],), paths=(str(record["path"]),),
            terrains=(record["terrain"],), executor="serial",
            graphs=options["graphs"] or None,
        )  # fmt: skip
        planned = {ep.key: ep for ep in plan_episodes(settings)}.get(episode_key(record))
        if planned is None:
            print(f"not in the plan of {config}: {episode_key(record)}", file=sys.stderr)
            bad += 1
            continue
        differ = _check_settings(planned, manifest)
        if differ:
            print(f"settings differ from {args.results}: {differ[0]}", file=sys.stderr)
            bad += 1
            continue
        row = render_one(record, outcome, planned, out_dir, args)
        bad += not row["reproduced"]
        print(
            f"{row['gif']}: {'reproduced' if row['reproduced'] else 'NOT REPRODUCED'}, "
            f"{row['bytes'] / 1e6:.2f} MB, {row['wall_s']:.0f} s wall for {row['sim_s']:.0f} s"
        )
        rows.append(row)
    lines = [
        f"# Videos of `{args.results}`",
        "",
        "One success and one failure (primary rule) per cell and controller: the first of "
        "each by (seed, path), re-run from the evaluation's plan and rendered by "
        "`benchmarks/make_videos.py`; each re-run reproduced its record (success, failure "
        f"reason, final position to 1 mm). {args.width} x {args.height} px, a frame every "
        f"{1 / args.fps:g} simulated s, played {args.speedup:g}x faster.",
        "",
        "| video | cell | controller | path | seed | outcome | simulated s | size | wall s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        if not row["reproduced"]:
            continue
        r = row["record"]
        result = "success" if r["success"] else f"failed: {r.get('failure_reason')}"
        lines.append(
            f"| ![{row['gif']}]({row['gif']}) | {r['terrain']} | {r['controller']} | "
            f"{r['path']} | {r['seed']} | {result} | {row['sim_s']:.1f} | "
            f"{row['bytes'] / 1e6:.2f} MB | {row['wall_s']:.0f} |"
        )
    (out_dir / "index.md").write_text("\n".join(lines) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
