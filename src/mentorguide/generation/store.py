"""The scenario store: a folder per exhibit, one scenario per parameter set, saved atomically.

Layout::

    ROOT/<exhibit_id>/<language>-<style>-<audience>-<length>.txt    the scenario text
    ROOT/<exhibit_id>/<language>-<style>-<audience>-<length>.json   its metadata sidecar

A newer scenario with the same parameters replaces the older one. Every file is written
to a temporary file in the same folder, flushed and ``fsync``-ed, moved over the old one
with ``os.replace`` (atomic on POSIX), and then the folder is ``fsync``-ed so the rename
itself survives a power cut. A process killed at any moment leaves the old file or the
new one, never a mix; stray temporary files start with ``.`` and are ignored (and
removed by :meth:`ScenarioStore.clean`).

:meth:`ScenarioStore.closest` picks the stored scenario nearest to the parameters asked
for, by the distance documented on :func:`parameter_distance`.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from mentorguide.errors import GenerationError
from mentorguide.generation.text import tolerance
from mentorguide.tour import GenerationParams

__all__ = [
    "ScenarioStore",
    "StoredScenario",
    "atomic_write_text",
    "describe_distance",
    "parameter_distance",
]

_SAFE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")
_NAME = re.compile(r"^(?P<language>[a-z]{2,8})-(?P<style>\w+)-(?P<audience>\w+)-(?P<length>\d+)$")


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically and durably (temp file, fsync, replace, fsync dir)."""
    folder = path.parent
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    tmp = Path(tmp_name)
    try:
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; a store is meant to be shared and read
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(folder)


def _fsync_dir(folder: Path) -> None:
    try:
        dir_fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(dir_fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(dir_fd)


def parameter_distance(
    asked: GenerationParams, stored: GenerationParams
) -> tuple[int, int, int, int, int]:
    """How far a stored scenario's parameters are from the ones asked for (smaller is closer).

    Compared lexicographically, in this order, and why:

    1. **language** (0 same, 1 different): a scenario in another language cannot be told
       to this group at all, so it loses to any same-language one;
    2. **length band**: ``ceil(|Δlength| / tolerance)`` of the asked length, so every
       length within the tolerance counts as "the right length" (0). Length comes next
       because it decides how long the group stands at the exhibit (the tour's timing);
    3. **style** (0 same, 1 different): formal vs humorous changes the tone, not the facts;
    4. **audience** (0 same, 1 different): the facts stay right for any audience, only the
       depth differs, so it is the softest criterion;
    5. the exact ``|Δlength|``, to break ties between equals above.
    """
    diff = abs(asked.length - stored.length)
    tol = max(1, tolerance(asked.length))
    band = 0 if diff <= tol else -(-diff // tol)
    return (
        int(asked.language != stored.language),
        band,
        int(asked.style != stored.style),
        int(asked.audience != stored.audience),
        diff,
    )


def describe_distance(asked: GenerationParams, stored: GenerationParams) -> str:
    """The distance in words, for the message that says which scenario was chosen and why."""
    parts = [
        "same language"
        if asked.language == stored.language
        else f"other language ({stored.language}, asked {asked.language})",
    ]
    diff = abs(asked.length - stored.length)
    if diff <= tolerance(asked.length):
        parts.append(f"length {stored.length} within tolerance of {asked.length}")
    else:
        parts.append(f"length {stored.length} vs {asked.length} asked")
    parts.append(
        "same style"
        if asked.style == stored.style
        else f"style {stored.style} (asked {asked.style})"
    )
    parts.append(
        "same audience"
        if asked.audience == stored.audience
        else f"audience {stored.audience} (asked {asked.audience})"
    )
    return ", ".join(parts)


@dataclass(frozen=True)
class StoredScenario:
    """One scenario in the store: its text file, parameters and metadata."""

    exhibit_id: str
    params: GenerationParams
    path: Path
    metadata: Mapping[str, Any]

    @property
    def sidecar(self) -> Path:
        return self.path.with_suffix(".json")

    def read_text(self) -> str:
        return self.path.read_text(encoding="utf-8")


class ScenarioStore:
    """Scenarios on disk under ``root``, one folder per exhibit."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    def __repr__(self) -> str:
        return f"ScenarioStore({str(self.root)!r})"

    def folder(self, exhibit_id: str) -> Path:
        if not _SAFE_ID.match(exhibit_id) or exhibit_id in (".", ".."):
            raise GenerationError(
                f"scenario store {self.root}: exhibit id {exhibit_id!r} cannot be a folder name; "
                f"use letters, digits, '_', '-' or '.' (as the corpus's lower_snake_case ids)"
            )
        return self.root / exhibit_id

    @staticmethod
    def file_stem(params: GenerationParams, kind: str = "multiagent") -> str:
        """``en-formal-adults-700``; a baseline-format scenario is ``baseline-en-…``."""
        stem = f"{params.language}-{params.style}-{params.audience}-{params.length}"
        return stem if kind == "multiagent" else f"{kind}-{stem}"

    def save(
        self,
        exhibit_id: str,
        text: str,
        params: GenerationParams,
        metadata: Mapping[str, Any] | None = None,
        *,
        kind: str | None = None,
    ) -> StoredScenario:
        """Store ``text`` for these parameters (replacing an older one), with its sidecar.

        The sidecar is written first and the scenario second, each atomically, so a
        scenario file never exists without metadata for it. ``kind`` (default: the
        metadata's ``format``, else ``multiagent``) keeps a baseline-format scenario of
        the same parameters apart (``baseline-…``).
        """
        folder = self.folder(exhibit_id)
        folder.mkdir(parents=True, exist_ok=True)
        kind = kind or str((metadata or {}).get("format") or "multiagent")
        stem = self.file_stem(params, kind)
        meta = {"exhibit": exhibit_id, "params": params.model_dump(), **dict(metadata or {})}
        meta["params"] = params.model_dump()
        meta["format"] = kind
        sidecar = folder / f"{stem}.json"
        path = folder / f"{stem}.txt"
        atomic_write_text(sidecar, json.dumps(meta, ensure_ascii=False, indent=2) + "\n")
        atomic_write_text(path, text if text.endswith("\n") else text + "\n")
        return StoredScenario(exhibit_id, params, path, meta)

    def scenarios(self, exhibit_id: str, kind: str = "multiagent") -> list[StoredScenario]:
        """Every stored scenario of an exhibit in format ``kind`` (parameters from the
        sidecar or the name)."""
        folder = self.folder(exhibit_id)
        if not folder.is_dir():
            return []
        found: list[StoredScenario] = []
        for path in sorted(folder.glob("*.txt")):
            if path.name.startswith("."):
                continue
            meta = _read_sidecar(path.with_suffix(".json"))
            named = path.stem.split("-", 1)[0] if not _NAME.match(path.stem) else "multiagent"
            if str(meta.get("format") or named) != kind:
                continue
            params = _params_of(path, meta)
            if params is not None:
                found.append(StoredScenario(exhibit_id, params, path, meta))
        return found

    def load(
        self, exhibit_id: str, params: GenerationParams, kind: str = "multiagent"
    ) -> StoredScenario | None:
        """The scenario stored for exactly these parameters (and format), if any."""
        for item in self.scenarios(exhibit_id, kind):
            if item.params == params:
                return item
        return None

    def closest(
        self, exhibit_id: str, params: GenerationParams, kind: str = "multiagent"
    ) -> StoredScenario | None:
        """The stored scenario nearest to ``params`` (:func:`parameter_distance`), if any."""
        items = self.scenarios(exhibit_id, kind)
        if not items:
            return None
        return min(
            items,
            key=lambda s: (parameter_distance(params, s.params), -_mtime(s.path), s.path.name),
        )

    def clean(self) -> int:
        """Remove temporary files left by killed writers; returns how many were removed."""
        removed = 0
        if not self.root.is_dir():
            return 0
        for tmp in self.root.glob("*/.*.tmp"):
            with contextlib.suppress(OSError):
                tmp.unlink()
                removed += 1
        return removed


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return 0.0


def _read_sidecar(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _params_of(path: Path, meta: Mapping[str, Any]) -> GenerationParams | None:
    raw = meta.get("params")
    if isinstance(raw, dict):
        try:
            return GenerationParams.model_validate(raw)
        except ValidationError:
            pass
    match = _NAME.match(path.stem) or _NAME.match(path.stem.split("-", 1)[-1])
    if match is None:
        return None
    try:
        return GenerationParams(
            language=match["language"],
            style=match["style"],
            audience=match["audience"],
            length=int(match["length"]),
        )
    except ValidationError:
        return None
