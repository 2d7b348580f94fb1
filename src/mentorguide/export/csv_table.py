"""A CSV table of action intervals: one row per executed action, in start order.

Columns: ``agent, action, source, priority, start, end, outcome`` (seconds, trace time),
then ``duration, action_id, parent, exhibit, by, reason, request_t, planned_t`` for
joins with other data. Opens in any spreadsheet, pandas or R.
"""

from __future__ import annotations

import csv
from pathlib import Path

from mentorguide.export import atomic_output
from mentorguide.export.model import Recording

__all__ = ["CSV_COLUMNS", "write_csv"]

CSV_COLUMNS: tuple[str, ...] = (
    "agent",
    "action",
    "source",
    "priority",
    "start",
    "end",
    "outcome",
    "duration",
    "action_id",
    "parent",
    "exhibit",
    "by",
    "reason",
    "request_t",
    "planned_t",
)


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6f}".rstrip("0").rstrip(".") if value == value else ""
    return str(value)


def write_csv(recording: Recording, out: Path) -> Path:
    """Write the action intervals of ``recording`` to ``out`` (atomically)."""
    with atomic_output(out) as tmp, tmp.open("w", encoding="utf-8", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for i in recording.intervals:
            writer.writerow(
                _cell(v)
                for v in (
                    i.agent,
                    i.action,
                    i.source,
                    i.priority,
                    i.start,
                    i.end,
                    i.outcome,
                    i.duration,
                    i.action_id,
                    i.parent,
                    i.exhibit,
                    i.by,
                    i.reason,
                    i.request_t,
                    i.planned_t,
                )
            )
    return out
