"""Rebuild each action's life (request → start → end) from trace events alone.

The metrics and the timeline picture both need, per action id, when it was asked for,
when it started, when and how it ended and what cut it off. The trace (SPEC §7) has
this spread over several events; :func:`action_records` folds them into one
:class:`ActionRecord` per action, and :func:`speech_intervals` does the same for the
robot's speech (speech start/end pairs minus recorded pauses).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from mentorguide.trace import TraceEvent, timed

__all__ = [
    "ActionRecord",
    "Interval",
    "SpeechSegment",
    "action_records",
    "clip",
    "intersect",
    "measure",
    "speech_intervals",
    "subtract",
    "trace_window",
    "union",
]

Interval = tuple[float, float]
"""A half-open time interval ``[start, end)`` in trace seconds."""


@dataclass(slots=True)
class ActionRecord:
    """One action as the trace tells it, from its request to its terminal event.

    ``outcome`` is the terminal event (``complete``, ``cancel``, ``fail``, ``ignore``) or
    ``None`` when the trace ends first. ``end_t`` is when it stopped executing (its
    terminal event's time) or ``None``. ``delays`` holds the times of its ``delay``
    events; ``waits_for`` the id it waited for last.
    """

    action_id: str
    action: str = ""
    agent: str | None = None
    source: str = "scenario"
    priority: int | None = None
    resources: tuple[str, ...] = ()
    parent: str | None = None
    offset: int | None = None
    planned_t: float | None = None
    request_t: float | None = None
    start_t: float | None = None
    end_t: float | None = None
    outcome: str | None = None
    by: str | None = None
    reason: str | None = None
    delays: list[float] = field(default_factory=list)
    waits_for: str | None = None
    delegate: str | None = None
    parts: list[str] = field(default_factory=list)

    @property
    def started(self) -> bool:
        return self.start_t is not None

    @property
    def tag_t(self) -> float | None:
        """The tag's planned speech time, else the time of its request."""
        return self.planned_t if self.planned_t is not None else self.request_t

    @property
    def kind(self) -> str:
        """The tag type: ``anim`` for ``anim:right_arm;wave;1``."""
        return self.action.split(":", 1)[0] if self.action else ""

    @property
    def params(self) -> tuple[str, ...]:
        """The tag's parameters as written in the trace."""
        if ":" not in self.action:
            return ()
        return tuple(p.strip() for p in self.action.split(":", 1)[1].split(";"))

    def interval(self, until: float) -> Interval | None:
        """When it executed; an action still running at the end runs ``until``."""
        if self.start_t is None:
            return None
        end = self.end_t if self.end_t is not None else until
        return (self.start_t, max(self.start_t, end))


def _resources(value: Any) -> tuple[str, ...] | None:
    if isinstance(value, list | tuple):
        return tuple(map(str, value))
    return None


_SETS_RESOURCES = frozenset({"request", "delegate", "start"})
_TERMINAL = frozenset({"complete", "cancel", "fail", "ignore"})


def action_records(events: Iterable[TraceEvent]) -> list[ActionRecord]:
    """One record per ``action_id``, in order of first appearance.

    Fields seen on later events (a ``start`` or ``delegate`` that names the resources
    actually held) override those of the request; a ``delegate`` is kept in
    :attr:`ActionRecord.delegate`.
    A second terminal event for the same id (an invariant violation) is ignored: the
    first one wins.
    """
    records: dict[str, ActionRecord] = {}
    for e in events:
        aid = e.get("action_id")
        if aid is None:
            continue
        aid = str(aid)
        rec = records.get(aid)
        if rec is None:
            rec = records[aid] = ActionRecord(action_id=aid)
        kind = e["event"]
        t = float(e["t"])
        is_request = kind == "request"
        if "action" in e and (not rec.action or is_request or kind == "start"):
            rec.action = str(e["action"])
        if "source" in e and (is_request or rec.request_t is None):
            rec.source = str(e["source"])
        if e.get("priority") is not None:
            rec.priority = int(e["priority"])
        if kind in _SETS_RESOURCES:
            res = _resources(e.get("resources"))
            if res is not None:
                rec.resources = res
            if kind == "delegate":
                # the agent that took (part of) the action over; the parts name their own
                if "delegate" in e:
                    rec.delegate = str(e["delegate"])
            elif "agent" in e:
                rec.agent = str(e["agent"])
        if e.get("parent") is not None:
            rec.parent = str(e["parent"])
        if is_request:
            rec.request_t = t
            if "offset" in e:
                rec.offset = int(e["offset"])
            if "planned_t" in e:
                rec.planned_t = float(e["planned_t"])
            continue
        if kind == "delay":
            rec.delays.append(t)
            if "waits_for" in e:
                rec.waits_for = str(e["waits_for"])
        elif kind == "start":
            if rec.start_t is None and rec.outcome is None:
                rec.start_t = t
        elif kind in _TERMINAL and rec.outcome is None:
            rec.outcome = kind
            if kind != "ignore":
                rec.end_t = t
            if "by" in e:
                rec.by = str(e["by"])
            if "reason" in e:
                rec.reason = str(e["reason"])
        if rec.request_t is None:
            rec.request_t = t
    for rec in records.values():
        if rec.parent is not None and rec.parent in records:
            records[rec.parent].parts.append(rec.action_id)
    return list(records.values())


# --------------------------------------------------------------------------- time sets


def union(intervals: Iterable[Interval]) -> list[Interval]:
    """Merge overlapping or touching intervals; empty ones vanish."""
    return _merged([(a, b) for a, b in intervals])


def _merged(spans: list[Interval]) -> list[Interval]:
    """:func:`union` of a list of tuples. What it gives is its own union:
    sorted, no empty intervals, each one starting after the previous one ended."""
    spans = [iv for iv in spans if iv[1] > iv[0]]
    spans.sort()
    out: list[Interval] = []
    for a, b in spans:
        if out and a <= out[-1][1]:
            if b > out[-1][1]:
                out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def measure(intervals: Iterable[Interval]) -> float:
    """Total length of the union of ``intervals``."""
    return _length(union(intervals))


def _length(merged: list[Interval]) -> float:
    """:func:`measure` of intervals that are already their union."""
    return sum(b - a for a, b in merged)


def clip(intervals: Iterable[Interval], window: Interval) -> list[Interval]:
    """The parts of ``intervals`` inside ``window``, merged."""
    lo, hi = window
    return _merged([(max(a, lo), min(b, hi)) for a, b in intervals])


def intersect(xs: Sequence[Interval], ys: Sequence[Interval]) -> list[Interval]:
    """Points in both interval sets."""
    out: list[Interval] = []
    ux, uy = union(xs), union(ys)
    i = j = 0
    while i < len(ux) and j < len(uy):
        a = max(ux[i][0], uy[j][0])
        b = min(ux[i][1], uy[j][1])
        if b > a:
            out.append((a, b))
        if ux[i][1] < uy[j][1]:
            i += 1
        else:
            j += 1
    return out


def subtract(xs: Sequence[Interval], ys: Sequence[Interval]) -> list[Interval]:
    """Points in ``xs`` and not in ``ys``."""
    return _subtract_merged(union(xs), union(ys))


def _subtract_merged(xs: list[Interval], holes: list[Interval]) -> list[Interval]:
    """:func:`subtract` of two unions; the result is its own union too."""
    out: list[Interval] = []
    for a, b in xs:
        cur = a
        for c, d in holes:
            if d <= cur or c >= b:
                continue
            if c > cur:
                out.append((cur, c))
            cur = max(cur, d)
            if cur >= b:
                break
        if cur < b:
            out.append((cur, b))
    return out


# --------------------------------------------------------------------------- speech


@dataclass(frozen=True, slots=True)
class SpeechSegment:
    """A stretch of speech as the trace records it (for the timeline's speech row)."""

    t: float
    kind: str
    name: str | None = None
    offset: int | None = None
    text: str | None = None
    length: int | None = None
    duration: float | None = None


def trace_window(events: Sequence[TraceEvent]) -> Interval:
    """The scenario's time span: first ``speech_start`` (else 0) → ``done`` (else last event)."""
    return _window(timed(events))


def _window(events: Sequence[TraceEvent]) -> Interval:
    """:func:`trace_window` of events without the header."""
    start = 0.0
    for e in events:
        if e["event"] == "speech_start":
            start = float(e["t"])
            break
    done: float | None = None
    for e in events:
        if e["event"] == "done":
            done = float(e["t"])
            break
    if done is None:
        done = max((float(e["t"]) for e in events), default=start)
    return (start, max(start, done))


def _pause_of(e: TraceEvent) -> float | None:
    value = e.get("pause")
    if isinstance(value, int | float) and value > 0:
        return float(value)
    return None


def speech_intervals(events: Sequence[TraceEvent]) -> list[Interval]:
    """When the robot is speaking: each ``speech_start``…``speech_end`` pair, minus pauses.

    A pause is a ``speech_mark`` (or ``speech_pause``-named mark) carrying
    ``"pause": SECONDS``: silence from its ``t`` (or from ``since``, for a pause recorded
    once it was over) for that long. Speech still open at the
    end of the trace runs to the trace's last event.
    """
    return _speech_intervals(timed(events))


def _speech_intervals(events: Sequence[TraceEvent]) -> list[Interval]:
    """:func:`speech_intervals` of events without the header."""
    spans: list[Interval] = []
    pauses: list[Interval] = []
    open_t: float | None = None
    last_t = float("-inf")  # the last event's time, as max() over them would give it
    for e in events:
        kind = e["event"]
        t = float(e["t"])
        if t > last_t:
            last_t = t
        if kind == "speech_mark":
            if "pause" in e:
                pause = _pause_of(e)
                if pause is not None:
                    since = e.get("since")
                    begin = float(since) if isinstance(since, int | float) else t
                    pauses.append((begin, begin + pause))
        elif kind == "speech_start":
            if open_t is None:
                open_t = t
        elif kind == "speech_end" and open_t is not None:
            spans.append((open_t, t))
            open_t = None
    if open_t is not None:
        spans.append((open_t, last_t))
    return subtract(spans, pauses)
