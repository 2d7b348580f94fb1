"""The trace: every decision and execution event, one JSON object per line (SPEC §7).

A :class:`Trace` is written to by the forest, the baseline and the player, and read by
the metrics, the timeline picture and the invariant checker. Events are plain
dictionaries with the SPEC's keys; absent keys are simply left out of the JSON.

The header. A trace of a run starts with one ``{"event": "header", "schema": 2, ...}``
record (:func:`make_header`): which version, profile, system, seed, clock, tour and
backend made it. It is the only record without ``t``. It is part of the stream
everywhere, so that a file, :attr:`Trace.events`, :func:`read_trace` and the live Zenoh
trace all hold the same records in the same order: ``Trace.events[0]`` and the file's
first line are the header (when one was set), a sink added to a trace that has one
receives it first. Readers that want the timed events only call :func:`timed` (metrics,
timeline, invariant checker and summary do; :meth:`Trace.of` never returns the header
unless asked for ``"header"``); :func:`header` returns it, or ``None`` for a headerless
list (a controller test's trace, an older file), which every reader still accepts.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, Literal

from mentorguide.errors import TraceError

__all__ = [
    "EVENT_KINDS",
    "HEADER",
    "SCHEMA",
    "TERMINAL_EVENTS",
    "TOUR_EVENT_KINDS",
    "EventKind",
    "TourEventKind",
    "Trace",
    "TraceEvent",
    "check_event",
    "header",
    "make_header",
    "read_trace",
    "timed",
    "wall_start",
    "write_trace",
]

TourEventKind = Literal[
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
"""The tour's events (SPEC §10), outside any one scenario's forest."""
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
    TourEventKind,
]
"""Scenario events (SPEC §7), the player's ``pause``/``resume`` (§11) and the tour's (§10)."""
EVENT_KINDS: frozenset[str] = frozenset(EventKind.__args__)  # type: ignore[attr-defined]
TOUR_EVENT_KINDS: frozenset[str] = frozenset(TourEventKind.__args__)  # type: ignore[attr-defined]
"""The tour's own events (SPEC §10): one list that the tour report and the exports extend."""
HEADER = "header"
"""The ``event`` of a trace's first record, the one record without ``t``."""
SCHEMA = 2
"""The trace format's version, in the header's ``schema``."""
TERMINAL_EVENTS: frozenset[str] = frozenset({"ignore", "complete", "cancel", "fail"})
"""Every ``request`` ends in exactly one of these."""

TraceEvent = dict[str, Any]
"""``{"t": float, "event": EventKind, ...}``; keys per SPEC §7: agent, action_id, action,
priority, resources, source, reason, by, offset, planned_t, parent, delegate, waits_for,
progress, text, since."""

Sink = Callable[[TraceEvent], None]

_HALF_EVEN = 1.5 * 2.0**52
"""``(y + _HALF_EVEN) - _HALF_EVEN`` is ``y`` rounded to an integer, half to even (|y| < 2⁵¹)."""


def round6(t: float) -> float:
    """``round(t, 6)``, the same float, at a third of its cost (trace times are rounded
    to the microsecond: one a record).

    ``t`` × 10⁶ rounded to an integer ``n`` is what ``round`` rounds the exact value to
    unless it lies within a rounding error of a half; then ``n / 1e6`` is the float
    nearest to ``n`` µs, as ``round`` gives. Near a half, at 0 (the sign of zero), past
    5·10⁵ s and for anything but a float, ``round`` itself.
    """
    y = t * 1e6
    n = (y + _HALF_EVEN) - _HALF_EVEN
    if -0.499 < y - n < 0.499 and n and -5e11 < y < 5e11 and type(t) is float:
        return n / 1e6
    return round(t, 6)


def round3(x: float) -> float:
    """``round(x, 3)``, the same float, by :func:`round6`'s construction (an action's
    progress is recorded to three digits: one a robot tick)."""
    y = x * 1e3
    n = (y + _HALF_EVEN) - _HALF_EVEN
    if -0.499 < y - n < 0.499 and n and -5e14 < y < 5e14 and type(x) is float:
        return n / 1e3
    return round(x, 3)


def make_header(
    *,
    profile: str,
    system: str,
    seed: int,
    clock: Literal["virtual", "real"],
    tour: str | None,
    backend: str,
    **extra: Any,
) -> TraceEvent:
    """The header record of a run's trace (SPEC §7): who made it and how.

    ``profile`` and ``tour`` are their ``name`` s (``tour`` ``None`` when the run had
    none). ``extra`` adds keys of the caller's own (a tour run names its stops, say); the
    SPEC's keys come first and cannot be overridden.
    """
    from mentorguide import __version__

    record: TraceEvent = {
        "event": HEADER,
        "schema": SCHEMA,
        "mentorguide": __version__,
        "profile": profile,
        "system": system,
        "seed": seed,
        "clock": clock,
        "tour": tour,
        "backend": backend,
    }
    for key, value in extra.items():
        if key in record:
            raise ValueError(f"make_header: '{key}' is a header key of its own; pass it by name")
        record[key] = value
    return record


def wall_start(origin: float | None) -> dict[str, str]:
    """The header's optional ``started``: the wall-clock time of ``t`` = 0 (ISO 8601, UTC,
    ms) for a real-clock run, from :meth:`mentorguide.clock.LoopClock.wall_origin`; empty
    in virtual time. Exports use it to line a recording up with video."""
    if origin is None:
        return {}
    from datetime import UTC, datetime

    return {"started": datetime.fromtimestamp(origin, UTC).isoformat(timespec="milliseconds")}


def header(events: Iterable[TraceEvent]) -> TraceEvent | None:
    """The header of a trace (its first record, when that is one), else ``None``."""
    for e in events:
        return e if e.get("event") == HEADER else None
    return None


def timed(events: Iterable[TraceEvent]) -> list[TraceEvent]:
    """The events without the header: what metrics, timelines and checkers read."""
    return [e for e in events if e.get("event") != HEADER]


class Trace:
    """An append-only list of events with optional live sinks (file, Zenoh, live view).

    ``clock`` gives each event's ``t`` unless the caller passes one. Events are written
    in non-decreasing ``t`` (SPEC §7): an event stamped earlier than the last one
    written (a real-time caller that read the clock before another writer got in) is
    stamped at that last time instead, so the file, the live sinks and the list always
    agree on one order, the order of writing. Callers that decide several events at
    once read the clock once and pass the same ``t`` to each.

    ``header`` (a :func:`make_header` record) becomes ``events[0]``; :meth:`set_header`
    sets it later.
    """

    def __init__(
        self, clock: Callable[[], float] | None = None, *, header: TraceEvent | None = None
    ) -> None:
        self.events: list[TraceEvent] = []
        self._clock = clock
        self._sinks: list[Sink] = []
        self._last_t = float("-inf")
        if header is not None:
            self.set_header(header)

    @property
    def header(self) -> TraceEvent | None:
        """The header record, or ``None`` when this trace has none."""
        return self.events[0] if self.events and self.events[0].get("event") == HEADER else None

    def set_header(self, record: TraceEvent) -> None:
        """Make ``record`` this trace's first record (replacing an earlier header)."""
        if record.get("event") != HEADER or "t" in record:
            raise ValueError("Trace.set_header: expected a make_header() record (no 't')")
        if self.header is not None:
            self.events[0] = record
        else:
            self.events.insert(0, record)
        for sink in self._sinks:
            sink(record)

    def bind_clock(self, clock: Callable[[], float]) -> None:
        self._clock = clock

    @property
    def last_t(self) -> float:
        """The ``t`` of the last event written (``-inf`` before the first)."""
        return self._last_t

    def add_sink(self, sink: Sink) -> None:
        """Call ``sink(event)`` for every event emitted from now on (the header at once,
        when there is one, so that every sink's stream starts like the file)."""
        self._sinks.append(sink)
        head = self.header
        if head is not None:
            sink(head)

    def remove_sink(self, sink: Sink) -> None:
        self._sinks.remove(sink)

    def emit(self, event: str, t: float | None = None, **fields: Any) -> TraceEvent:
        """Record one event; ``None``-valued fields are left out.

        ``t`` is the event's time (default: the clock now); it is never earlier than
        the last written event's (see the class docstring).
        """
        if t is None:
            t = self._clock() if self._clock is not None else 0.0
        stamp = round6(t)
        if stamp < self._last_t:
            stamp = self._last_t
        else:
            self._last_t = stamp
        record: TraceEvent = {"t": stamp, "event": event}
        for key, value in fields.items():
            if value is not None:
                record[key] = value
        self.events.append(record)
        if self._sinks:  # no list iterator a record when there is no sink (most runs)
            for sink in self._sinks:
                sink(record)
        return record

    def append(self, record: TraceEvent) -> TraceEvent:
        """Record an event built by the caller: ``{"t": ..., "event": ..., ...}`` with no
        ``None`` values, keys in the order they are to be written.

        The forest's hot path builds its records directly (a kwargs dict and a filtered
        copy per event were half the cost of a decision); ``t`` is kept non-decreasing
        here exactly as :meth:`emit` keeps it.
        """
        t = record["t"]
        y = t * 1e6  # round6(t), inlined: a call is a third of its cost
        n = (y + _HALF_EVEN) - _HALF_EVEN
        if -0.499 < y - n < 0.499 and n and -5e11 < y < 5e11 and type(t) is float:
            stamp = n / 1e6
        else:
            stamp = round(t, 6)
        if stamp < self._last_t:
            stamp = self._last_t
        else:
            self._last_t = stamp
        record["t"] = stamp
        self.events.append(record)
        if self._sinks:  # see emit
            for sink in self._sinks:
                sink(record)
        return record

    def of(self, *events: str) -> list[TraceEvent]:
        """The events of the given kinds, in order (the header only if ``"header"`` is
        asked for)."""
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


def _no_constants(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows (a finite number is expected)")


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_number(value: object, key: str) -> str | None:
    if not _is_number(value):
        return f"'{key}' must be a number (got {_shown(value)})"
    if isinstance(value, float) and not math.isfinite(value):
        return f"'{key}' must be a finite number (got {value})"
    return None


def _shown(value: object) -> str:
    text = json.dumps(value) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 40 else text[:39] + "…"


_STRING_KEYS = ("event", "agent", "action", "source", "reason", "by", "parent", "text", "rule")
_NUMBER_KEYS = ("planned_t", "duration", "progress", "heading", "since")
_INT_KEYS = ("priority", "offset")


def check_event(record: object, *, first: bool = False) -> str | None:
    """What is wrong with one trace event (SPEC §7 field types), or ``None``.

    ``first``: the line is the trace's first, where a header (``"event": "header"``,
    no ``t``) may stand.
    """
    if not isinstance(record, dict):
        return f"a trace event is a JSON object (got {type(record).__name__})"
    event = record.get("event")
    if not isinstance(event, str) or not event:
        return "a trace event needs an 'event' key holding a string"
    if event == "header":
        if not first:
            return "the header must be the trace's first line"
        schema = record.get("schema")
        if schema is not None and (not isinstance(schema, int) or isinstance(schema, bool)):
            return f"'schema' must be an integer (got {_shown(schema)})"
        return None
    if "t" not in record:
        return "a trace event needs 't' and 'event' keys"
    problem = _check_number(record["t"], "t")
    if problem is not None:
        return problem
    for key in _STRING_KEYS:
        value = record.get(key)
        if value is not None and not isinstance(value, str):
            return f"'{key}' must be a string (got {_shown(value)})"
    for key in _NUMBER_KEYS:
        if record.get(key) is not None:
            problem = _check_number(record[key], key)
            if problem is not None:
                return problem
    for key in _INT_KEYS:
        value = record.get(key)
        if value is not None and (not isinstance(value, int) or isinstance(value, bool)):
            return f"'{key}' must be an integer (got {_shown(value)})"
    action_id = record.get("action_id")
    if action_id is not None and (
        not isinstance(action_id, (str, int)) or isinstance(action_id, bool)
    ):
        return f"'action_id' must be a string (got {_shown(action_id)})"
    resources = record.get("resources")
    if resources is not None and (
        not isinstance(resources, list) or not all(isinstance(r, str) for r in resources)
    ):
        return f"'resources' must be a list of strings (got {_shown(resources)})"
    target = record.get("target")
    if target is not None and (
        not isinstance(target, list)
        or len(target) != 3
        or any(_check_number(v, "target") for v in target)
    ):
        return f"'target' must be [x, y, z], three finite numbers (got {_shown(target)})"
    return None


def read_trace(path: str | Path) -> list[TraceEvent]:
    """Read a JSONL trace, checked line by line (SPEC §7).

    Refused with :class:`~mentorguide.errors.TraceError` (a ``ValueError``) naming the
    file and the line: a path that is not a regular file (a folder, a FIFO, a device),
    text that is not UTF-8 or not JSON, numbers JSON does not allow (``NaN``) or too long
    to convert, nesting too deep, fields of the wrong type, and events that go back in
    time. The first line may be a header (``"event": "header"``, without ``t``).
    """
    from mentorguide._files import check_regular_file

    events: list[TraceEvent] = []
    p = Path(path)
    check_regular_file(p, what="JSONL trace file", error=TraceError)
    last_t: float | None = None
    last_line = 0
    seen_any = False
    with p.open(encoding="utf-8") as fh:
        lineno = 0
        while True:
            try:
                line = fh.readline()
            except UnicodeDecodeError as exc:
                raise TraceError(
                    f"{p}: not UTF-8 text ({exc.reason} on line {lineno + 1}); a trace is "
                    f"UTF-8 JSONL"
                ) from None
            if not line:
                break
            lineno += 1
            line = line.strip()
            if not line:
                continue
            try:
                record = json.loads(line, parse_constant=_no_constants)
            except json.JSONDecodeError as exc:
                raise TraceError(f"{p}:{lineno}: not a JSON object: {exc.msg}") from None
            except RecursionError:
                raise TraceError(f"{p}:{lineno}: nested too deeply to be a trace event") from None
            except ValueError as exc:  # NaN/Infinity, an integer of thousands of digits
                raise TraceError(f"{p}:{lineno}: {exc}") from None
            problem = check_event(record, first=not seen_any)
            if problem is not None:
                raise TraceError(f"{p}:{lineno}: {problem}")
            seen_any = True
            t = record.get("t")
            if t is not None:
                if last_t is not None and t < last_t:
                    raise TraceError(
                        f"{p}:{lineno}: event '{record['event']}' at t={t} goes back in time "
                        f"(line {last_line} is at t={last_t}); trace events are written in "
                        f"non-decreasing t (SPEC §7)"
                    )
                last_t, last_line = t, lineno
            events.append(record)
    return events
