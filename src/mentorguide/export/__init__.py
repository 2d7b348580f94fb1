"""Recordings for the tools robotics and HRI people use: MCAP, rosbag2, ELAN, CSV.

``export_trace`` turns a trace (scenario or tour, with or without a header) into one
file: the pure step in :mod:`mentorguide.export.model` derives intervals, words and the
robot's pose, gaze and pointing over time; one module per format only serialises.
The MCAP and rosbag2 writers and the live Foxglove stream need the ``export`` extra
(``pip install 'mentorguide[export]'``); ELAN and CSV need nothing.
"""

from __future__ import annotations

import contextlib
import importlib
import shutil
from collections.abc import Iterable, Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

from mentorguide.errors import ExportError
from mentorguide.export.model import Recording, Room, build_recording, room_from_tour
from mentorguide.trace import TraceEvent

__all__ = [
    "FORMATS",
    "INSTALL_HINT",
    "atomic_output",
    "base_ns",
    "detect_format",
    "export_trace",
    "require",
]

INSTALL_HINT = "pip install 'mentorguide[export]'"

FORMATS: dict[str, str] = {
    "mcap": "MCAP for Foxglove (JSON channels, Foxglove 3D schemas)",
    "rosbag2": "ROS 2 bag folder (sqlite3, standard message types)",
    "eaf": "ELAN annotation file (EAF 3.0, milliseconds)",
    "csv": "CSV table of action intervals",
}
"""Export formats and what each one is."""

_EXTENSIONS = {".mcap": "mcap", ".eaf": "eaf", ".csv": "csv", ".db3": "rosbag2", ".bag": "rosbag2"}


def detect_format(out: str | Path, given: str | None = None) -> str:
    """The format named by ``given``, else by the output's extension (a folder: rosbag2)."""
    if given is not None:
        if given not in FORMATS:
            raise ExportError(
                f"export: unknown format '{given}'; expected one of {', '.join(FORMATS)}"
            )
        return given
    path = Path(out)
    fmt = _EXTENSIONS.get(path.suffix.lower())
    if fmt is not None:
        return fmt
    if path.suffix == "" or path.is_dir():
        return "rosbag2"
    raise ExportError(
        f"export: {path}: cannot tell the format from the extension '{path.suffix}'; "
        "use .mcap, .eaf, .csv or a folder name (rosbag2), or pass --format "
        f"{'|'.join(FORMATS)}"
    )


def require(module: str, what: str) -> Any:
    """Import an optional dependency, or say which extra brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ExportError(
            f"{what} needs the '{module.split('.')[0]}' package, which is not installed; "
            f"install the export extra: {INSTALL_HINT}"
        ) from exc


def base_ns(header: TraceEvent | None, start: float | str | None = None) -> int:
    """Nanoseconds added to every trace time: ``start`` (Unix seconds or ISO 8601), else
    the header's ``started`` when a real-clock trace records one, else 0 (virtual time
    starts at the epoch)."""
    value: Any = start
    if value is None and header is not None and header.get("clock") == "real":
        value = header.get("started")
    if value is None:
        return 0
    if isinstance(value, int | float) and not isinstance(value, bool):
        return round(float(value) * 1_000_000_000)
    try:
        return round(float(str(value)) * 1_000_000_000)
    except ValueError:
        pass
    try:
        when = datetime.fromisoformat(str(value).replace("Z", "+00:00"))
    except ValueError as exc:
        raise ExportError(
            f"export: start time '{value}': expected Unix seconds or ISO 8601 "
            "(e.g. 2026-05-04T10:00:00+00:00)"
        ) from exc
    return round(when.timestamp() * 1_000_000_000)


@contextlib.contextmanager
def atomic_output(out: Path) -> Iterator[Path]:
    """A temporary path beside ``out`` that replaces ``out`` only when the block succeeds."""
    if out.is_dir() and not _is_earlier_bag(out):
        raise ExportError(
            f"export: {out} is a folder that holds other files; a rosbag2 is a folder of its "
            "own and would replace it whole: give a new folder name (a file name for mcap, "
            "eaf, csv)"
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    _remove(tmp)
    try:
        yield tmp
        if out.is_dir() and not tmp.is_dir():
            raise ExportError(f"export: {out} is a folder; give a file name")
        _remove(out)
        tmp.replace(out)
    finally:
        _remove(tmp)


def _is_earlier_bag(folder: Path) -> bool:
    """An empty folder, or a rosbag2 as this module writes it (metadata.yaml and the
    bag's files named after the folder): the only folders an export may replace."""
    entries = list(folder.iterdir())
    return all(
        e.is_file() and (e.name == "metadata.yaml" or e.name.startswith(folder.name + "."))
        for e in entries
    ) and (not entries or any(e.name == "metadata.yaml" for e in entries))


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()


def export_trace(
    events: Iterable[TraceEvent],
    out: str | Path,
    *,
    fmt: str | None = None,
    tour: Any = None,
    start: float | str | None = None,
    media: str | Path | None = None,
) -> Path:
    """Write ``events`` to ``out`` as ``fmt`` (default: from the extension).

    ``tour`` (a :class:`mentorguide.tour.Tour`) places exhibits and listeners for traces
    that do not record their targets; ``start`` shifts log times to wall-clock time;
    ``media`` links a video or audio file into an ELAN document.
    """
    target = Path(out)
    kind = detect_format(target, fmt)
    room = room_from_tour(tour) if tour is not None else Room()
    recording: Recording = build_recording(list(events), room)
    offset = base_ns(recording.header, start)
    if kind == "mcap":
        require("mcap.writer", "MCAP export")
        from mentorguide.export.mcap_file import write_mcap

        return write_mcap(recording, target, base_ns=offset)
    if kind == "rosbag2":
        require("rosbags.rosbag2", "rosbag2 export")
        from mentorguide.export.rosbag2 import write_rosbag2

        return write_rosbag2(recording, target, base_ns=offset)
    if kind == "eaf":
        from mentorguide.export.elan import write_eaf

        return write_eaf(recording, target, media=media)
    from mentorguide.export.csv_table import write_csv

    return write_csv(recording, target)
