"""An evaluation's results folder: episodes appended as they finish, and resumable.

``DIR/episodes.jsonl``
    One SPEC §8 record per finished episode, one complete line each, written with one
    ``write`` and then flushed and fsync'ed, so a crash can tear at most the last line.
    A last line without its newline (or one that is not JSON) is such a torn write: it
    is dropped (and cut off the file on resume). A bad line anywhere else is damage the
    store did not cause, and reading refuses it, naming the line.
``DIR/settings.json``
    The manifest: the settings that change results (:func:`gaitgraph.protocol.result_settings`,
    readable, and their sha256), the episode keys of the plan in cell order, and the
    command. ``--resume`` refuses a folder written with other settings, naming the first
    setting that differs; the plan itself (controllers, paths, terrains, conditions,
    repeats) may grow or shrink between runs.
``DIR/errors.jsonl``
    Episodes that raised instead of finishing (key and reason). They are not results:
    ``--resume`` runs them again.
"""

from __future__ import annotations

import gzip
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from gaitgraph.errors import UserError
from gaitgraph.output import to_jsonable
from gaitgraph.protocol import episode_key, settings_hash
from training.atomic import write_atomic

__all__ = [
    "EPISODES_FILE",
    "ERRORS_FILE",
    "MANIFEST_FILE",
    "EpisodeStore",
    "order_records",
    "read_episodes",
    "parse_episodes",
    "read_records",
    "read_manifest",
]

EPISODES_FILE = "episodes.jsonl"
MANIFEST_FILE = "settings.json"
ERRORS_FILE = "errors.jsonl"
MANIFEST_VERSION = 1

Key = tuple[str, str, str, str, int]


def read_episodes(path: str | Path) -> tuple[list[dict[str, Any]], int]:
    """The records of an ``episodes.jsonl`` and the byte length of its intact part.

    A torn last line is left out (the intact length then ends before it); a line that is
    not a JSON object elsewhere raises :class:`UserError` naming the line.
    """
    return parse_episodes(Path(path).read_bytes(), path)


def parse_episodes(data: bytes, name: str | Path) -> tuple[list[dict[str, Any]], int]:
    """:func:`read_episodes` of the bytes ``data`` of a file called ``name`` (e.g. a
    decompressed ``episodes.jsonl.gz``)."""
    *complete, _tail = data.split(b"\n")
    # ``_tail`` is what follows the last newline: empty in an intact file, the start of a
    # line when a write was cut (a record is written whole, with its newline, in one go)
    records: list[dict[str, Any]] = []
    for number, line in enumerate(complete, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except ValueError as exc:
            raise UserError(f"{name}: line {number} is not JSON ({exc})") from None
        if not isinstance(record, dict):
            raise UserError(f"{name}: line {number} is not a JSON object")
        records.append(record)
    intact = sum(len(line) + 1 for line in complete)
    return records, intact


def read_records(source: str | Path) -> list[dict[str, Any]]:
    """The records of a results folder or of an ``episodes.jsonl[.gz]`` file: a folder's
    ``episodes.jsonl``, else its ``episodes.jsonl.gz`` (the committed results are
    compressed). A torn last line is left out, as ``gaitgraph report`` does."""
    path = Path(source)
    if path.is_dir():
        plain = path / EPISODES_FILE
        path = plain if plain.exists() else path / f"{EPISODES_FILE}.gz"
    if not path.is_file():
        raise UserError(f"{source}: no {EPISODES_FILE} (or {EPISODES_FILE}.gz) there")
    data = path.read_bytes()
    if path.suffix == ".gz":
        data = gzip.decompress(data)
    return parse_episodes(data, path)[0]


def read_manifest(directory: str | Path) -> dict[str, Any] | None:
    """``DIR/settings.json`` (None when there is none)."""
    file = Path(directory) / MANIFEST_FILE
    if not file.is_file():
        return None
    try:
        manifest = json.loads(file.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"{file}: not a readable manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("version") != MANIFEST_VERSION:
        raise UserError(f"{file}: manifest version {manifest.get('version')!r}, expected 1")
    return manifest


def _items(settings: Mapping[str, Any]) -> set[str]:
    """The plan items named in a manifest's settings (``controller.proposed``,
    ``terrain.boards@0.10``, ...), found by their markers: ``controller.NAME`` and
    ``condition.NAME`` (the name itself), ``terrain.LABEL.kind``, ``path.NAME.sha256``. A
    label may hold dots (``boards@0.10``), so items are not found by splitting names."""
    items = set()
    for name in settings:
        for prefix, suffix in (("terrain.", ".kind"), ("path.", ".sha256")):
            if (
                name.startswith(prefix)
                and name.endswith(suffix)
                and len(name) > len(prefix + suffix)
            ):
                items.add(name[: -len(suffix)])
        head, _, rest = name.partition(".")
        if head in ("controller", "condition") and rest and settings[name] == rest:
            items.add(name)
    return items


def _scoped_item(name: str, items: set[str]) -> str | None:
    """``controller.proposed.top_k`` -> ``controller.proposed``: the item of the plan whose
    setting ``name`` is (the longest matching item), compared only when both runs have
    the item; None for a setting shared by every episode."""
    matches = [i for i in items if name == i or name.startswith(i + ".")]
    return max(matches, key=len) if matches else None


def _first_difference(saved: Mapping[str, Any], current: Mapping[str, Any]) -> str | None:
    items = _items(saved) | _items(current)
    saved_items = {_scoped_item(n, items) for n in saved} - {None}
    current_items = {_scoped_item(n, items) for n in current} - {None}
    shared_items = saved_items & current_items
    for name in sorted(set(saved) | set(current)):
        item = _scoped_item(name, items)
        if item is not None and item not in shared_items:
            continue  # an item only one run has: the plan changed, not a setting
        missing = object()
        old, new = saved.get(name, missing), current.get(name, missing)
        if old != new:
            was = "not set" if old is missing else repr(old)
            now = "not set" if new is missing else repr(new)
            return f"{name} is {was} there and {now} in this run"
    return None


class EpisodeStore:
    """The results folder of one evaluation (see the module help). Use :meth:`open`."""

    def __init__(self, directory: Path, records: list[dict[str, Any]], plan: list[Key]) -> None:
        self.directory = directory
        self.records = records
        self.plan = plan
        self._keys = {episode_key(r) for r in records}
        self._fh = open(directory / EPISODES_FILE, "ab")  # noqa: SIM115 (closed in close())

    @classmethod
    def open(
        cls,
        directory: str | Path,
        settings: Mapping[str, Any],
        plan: Sequence[Key],
        resume: bool,
        command: Sequence[str] = (),
    ) -> EpisodeStore:
        """Open DIR for an evaluation with ``settings`` (flat, JSON-able) and ``plan`` (the
        episode keys in cell order). Without ``resume`` DIR must hold no episodes; with it,
        DIR's settings must equal ``settings`` (else :class:`UserError` naming the setting).
        """
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        episodes = directory / EPISODES_FILE
        manifest = read_manifest(directory)
        settings = json.loads(json.dumps(to_jsonable(dict(settings)), allow_nan=False))
        records: list[dict[str, Any]] = []
        old_plan: list[Key] = []
        if not resume:
            held = episodes.is_file() and episodes.stat().st_size > 0
            if held or manifest is not None:
                raise UserError(
                    f"--out {directory} already holds an evaluation: add --resume to continue "
                    "it, or choose another --out"
                )
        elif manifest is None:
            if episodes.is_file() and episodes.stat().st_size > 0:
                raise UserError(
                    f"--resume: {directory} has episodes but no {MANIFEST_FILE}, so its "
                    "settings cannot be checked; choose another --out"
                )
        else:
            if manifest.get("settings_sha256") != settings_hash(settings):
                difference = _first_difference(manifest.get("settings", {}), settings)
                if difference is not None:
                    raise UserError(
                        f"--resume: {directory} was written with other settings: {difference}; "
                        "use its settings or another --out"
                    )
            old_plan = [tuple(k) for k in manifest.get("plan", [])]
            if episodes.is_file():
                records, intact = read_episodes(episodes)
                if intact < episodes.stat().st_size:
                    os.truncate(episodes, intact)  # drop the torn last line
        plan = list(plan)
        planned = set(plan)
        plan += [k for k in old_plan if k not in planned]
        write_atomic(
            directory / MANIFEST_FILE,
            json.dumps(
                {
                    "version": MANIFEST_VERSION,
                    "settings_sha256": settings_hash(settings),
                    "settings": settings,
                    "command": list(command),
                    "plan": [list(k) for k in plan],
                },
                indent=1,
            ),
        )
        return cls(directory, records, plan)

    def __enter__(self) -> EpisodeStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._fh.close()

    def has(self, key: Key) -> bool:
        return key in self._keys

    def append(self, record: Mapping[str, Any]) -> None:
        """Add one finished episode: one line, written, flushed and fsync'ed."""
        line = json.dumps(to_jsonable(dict(record)), allow_nan=False) + "\n"
        self._fh.write(line.encode())
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.records.append(dict(record))
        self._keys.add(episode_key(record))

    def append_error(self, key: Key, reason: str) -> None:
        """Note an episode that raised (``errors.jsonl``); it stays missing from the results."""
        names = ("controller", "path", "terrain", "condition", "seed")
        entry = {**dict(zip(names, key, strict=True)), "error": reason}
        with open(self.directory / ERRORS_FILE, "a") as fh:
            fh.write(json.dumps(entry) + "\n")

    def ordered_records(self) -> list[dict[str, Any]]:
        """The records in plan (cell) order, whatever order they finished in."""
        return order_records(self.records, self.plan)


def order_records(records: Sequence[Mapping[str, Any]], plan: Sequence[Key]) -> list[dict]:
    """``records`` sorted by the position of their key in ``plan`` (unknown keys last)."""
    position = {tuple(k): i for i, k in enumerate(plan)}
    end = len(position)
    return sorted((dict(r) for r in records), key=lambda r: position.get(episode_key(r), end))
