"""The trace: every decision and execution event, one JSON object per line (SPEC §7).

A :class:`Trace` is written to by the forest, the baseline and the player, and read by
the metrics, the timeline picture and the invariant checker. Events are plain
dictionaries with the SPEC's keys; absent keys are simply left out of the JSON.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, Literal

__all__ = [
    "EVENT_KINDS",
    "TERMINAL_EVENTS",
    "EventKind",
    "Trace",
    "TraceEvent",
    "read_trace",
    "write_trace",
]

EventKind = Literal[
    "speech_start",
    "speech_mark",
    "speech_end",
    "request",
    "delay",
    "delegate",
    "ignore",
    "start",
    "progress",
    "cancel",
    "complete",
    "fail",
    "done",
    "pause",
    "resume",
    "header",
    "tour_start",
    "nav_start",
    "nav_progress",
    "nav_done",
    "nav_fail",
    "exhibit_start",
    "exhibit_done",
    "operator",
    "tour_done",
]
"""Scenario events (SPEC §7), the player's ``pause``/``resume`` (§11) and the tour's (§10)."""
EVENT_KINDS: frozenset[str] = frozenset(EventKind.__args__)  # type: ignore[attr-defined]
TERMINAL_EVENTS: frozenset[str] = frozenset({"ignore", "complete", "cancel", "fail"})
"""Every ``request`` ends in exactly one of these."""

TraceEvent = dict[str, Any]
"""``{"t": float, "event": EventKind, ...}``; keys per SPEC §7: agent, action_id, action,
priority, resources, source, reason, by, offset, planned_t, parent, delegate, waits_for,
progress, text, since."""

Sink = Callable[[TraceEvent], None]


class Trace:
    """An append-only list of events with optional live sinks (file, Zenoh, live view).

    ``clock`` gives each event's ``t`` unless the caller passes one. Events are written
    in non-decreasing ``t`` (SPEC §7): an event stamped earlier than the last one
    written (a real-time caller that read the clock before another writer got in) is
    stamped at that last time instead, so the file, the live sinks and the list always
    agree on one order, the order of writing. Callers that decide several events at
    once read the clock once and pass the same ``t`` to each.
    """

    def __init__(self, clock: Callable[[], float] | None = None) -> None:
        self.events: list[TraceEvent] = []
        self._clock = clock
        self._sinks: list[Sink] = []
        self._last_t = float("-inf")

    def bind_clock(self, clock: Callable[[], float]) -> None:
        self._clock = clock

    @property
    def last_t(self) -> float:
        """The ``t`` of the last event written (``-inf`` before the first)."""
        return self._last_t

    def add_sink(self, sink: Sink) -> None:
        """Call ``sink(event)`` for every event emitted from now on."""
        self._sinks.append(sink)

    def remove_sink(self, sink: Sink) -> None:
        self._sinks.remove(sink)

    def emit(self, event: str, t: float | None = None, **fields: Any) -> TraceEvent:
        """Record one event; ``None``-valued fields are left out.

        ``t`` is the event's time (default: the clock now); it is never earlier than
        the last written event's (see the class docstring).
        """
        if t is None:
            t = self._clock() if self._clock is not None else 0.0
        stamp = round(t, 6)
        if stamp < self._last_t:
            stamp = self._last_t
        else:
            self._last_t = stamp
        record: TraceEvent = {"t": stamp, "event": event}
        for key, value in fields.items():
            if value is not None:
                record[key] = value
        self.events.append(record)
        for sink in self._sinks:
            sink(record)
        return record

    def of(self, *events: str) -> list[TraceEvent]:
        """The events of the given kinds, in order."""
        wanted = set(events)
        return [e for e in self.events if e["event"] in wanted]

    def __iter__(self) -> Iterator[TraceEvent]:
        return iter(self.events)

    def __len__(self) -> int:
        return len(self.events)

    def to_jsonl(self) -> str:
        return "".join(json.dumps(e, ensure_ascii=False) + "\n" for e in self.events)

    def write(self, path: str | Path) -> Path:
        return write_trace(self.events, path)


def write_trace(events: Iterable[TraceEvent], path: str | Path) -> Path:
    """Write events as JSONL atomically (temporary file, then rename)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(target.name + ".tmp")
    try:
        with tmp.open("w", encoding="utf-8") as fh:
            for e in events:
                fh.write(json.dumps(e, ensure_ascii=False) + "\n")
        tmp.replace(target)
    except BaseException:
        tmp.unlink(missing_ok=True)  # never leave a half-written trace behind
        raise
    return target


def read_trace(path: str | Path) -> list[TraceEvent]:
    """Read a JSONL trace; a malformed line raises ``ValueError`` naming file and line."""
    events: list[TraceEvent] = []
    p = Path(path)
    with p.open(encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, start=1):
            line = line.strip()
            if not line:
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{p}:{lineno}: not a JSON object: {exc.msg}") from exc
            if not isinstance(record, dict) or "event" not in record:
                raise ValueError(f"{p}:{lineno}: a trace event needs 't' and 'event' keys")
            if "t" not in record and record["event"] != "header":  # the header has no 't'
                raise ValueError(f"{p}:{lineno}: a trace event needs 't' and 'event' keys")
            events.append(record)
    return events
