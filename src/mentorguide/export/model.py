"""The one pure step of every export: a trace becomes intervals, marks and body state.

Each file format (MCAP, rosbag2, ELAN, CSV) and the live Foxglove stream only serialise
what :class:`RecordingBuilder` derives from the trace, so they can never disagree about
when an action ran or where the robot looked. The builder is incremental: the live
stream feeds it one event at a time and publishes what each event changed; an export
feeds it a whole trace and takes the finished :class:`Recording`.

What it derives (SPEC §7, §10):

- one :class:`ActionInterval` per executed action (a ``start``), from its ``start`` to
  its terminal event (``complete``, ``cancel``, ``fail``; ``unfinished`` at the end of
  a truncated trace); action ids are scoped per scenario, so a tour whose exhibits each
  count from ``a1`` keeps them apart;
- the :class:`Decision` of every ignored and delayed request, and every delegation;
- the spoken :class:`Word` s (end = the next word, pause or speech end) and other marks;
- :class:`Span` s of the tour: exhibits (``exhibit_start`` → ``exhibit_done``),
  navigation (``nav_start`` → ``nav_done``/``nav_fail``) and operator pauses;
- the robot's state over time: base pose (x, y, heading; navigation moves it), the torso's
  turn relative to the base (``<turn:…>`` headings are in the robot's frame, SPEC §10),
  gaze target, the target each arm points at, and each agent's action and progress.

Targets come from the trace when it records them (``target``, ``heading``, ``person`` on
``start``); older traces are resolved against the tour (exhibit positions, the audience),
and a listener whose index was not recorded is drawn at the audience centre, marked
``approximate``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from mentorguide.trace import TOUR_EVENT_KINDS, TraceEvent

__all__ = [
    "ARM_SIDE",
    "HEAD_HEIGHT",
    "SHOULDER_HEIGHT",
    "TOUR_EVENTS",
    "ActionInterval",
    "AgentSample",
    "AudienceSample",
    "Change",
    "Decision",
    "GazeSample",
    "Mark",
    "PointSample",
    "PoseSample",
    "Recording",
    "RecordingBuilder",
    "Room",
    "Span",
    "Word",
    "build_recording",
    "event_time",
    "room_from_tour",
]

Vec3 = tuple[float, float, float]

HEAD_HEIGHT = 1.5
"""Metres above the floor where gaze lines start (MENTOR-1 is 1.5 m tall)."""
SHOULDER_HEIGHT = 1.25
"""Metres above the floor where pointing lines start."""
ARM_SIDE = 0.22
"""Metres from the robot's axis to each shoulder (+ left, − right)."""

TOUR_EVENTS: frozenset[str] = TOUR_EVENT_KINDS | {"pause", "resume", "question", "answer"}
"""The tour-level and interaction events of SPEC §10 and §11 (outside the forest)."""

_TERMINAL = {"complete", "cancel", "fail"}


@dataclass(frozen=True, slots=True)
class Room:
    """What the export knows of the room: where the robot starts, listeners, exhibits."""

    robot_start: Vec3 = (0.0, 0.0, 0.0)
    audience: tuple[Vec3, ...] = ((2.0, 0.0, 1.6),)
    exhibits: Mapping[str, Vec3] = field(default_factory=dict)
    titles: Mapping[str, str] = field(default_factory=dict)
    start_heading: float = 0.0
    exhibit_audience: Mapping[str, tuple[Vec3, ...]] = field(default_factory=dict)
    """Listeners given for one exhibit (SPEC §10), where the tour file has them."""

    def audience_at(
        self, x: float, y: float, heading: float, exhibit: str | None = None
    ) -> tuple[Vec3, ...]:
        """The listeners with the robot at (x, y, heading): the exhibit's own, or the
        tour's moved rigidly with the robot (SPEC §10)."""
        if exhibit is not None and exhibit in self.exhibit_audience:
            return self.exhibit_audience[exhibit]
        turn = math.radians(heading - self.start_heading)
        c, s = math.cos(turn), math.sin(turn)
        sx, sy, _ = self.robot_start
        return tuple(
            (x + c * (px - sx) - s * (py - sy), y + s * (px - sx) + c * (py - sy), pz)
            for px, py, pz in self.audience
        )

    @property
    def audience_centre(self) -> Vec3:
        return _centre(self.audience)


def room_from_tour(tour: Any) -> Room:
    """A :class:`Room` from a :class:`mentorguide.tour.Tour` (or anything shaped like it)."""
    exhibits = {e.id: tuple(float(v) for v in e.position) for e in tour.exhibits}
    titles = {e.id: e.title for e in tour.exhibits if e.title}
    own = {
        e.id: tuple(tuple(float(v) for v in p) for p in e.audience)
        for e in tour.exhibits
        if getattr(e, "audience", None)
    }
    return Room(
        robot_start=tuple(float(v) for v in tour.robot_start),  # type: ignore[arg-type]
        audience=tuple(tuple(float(v) for v in p) for p in tour.audience),  # type: ignore[misc]
        exhibits=exhibits,  # type: ignore[arg-type]
        titles=titles,
        start_heading=float(getattr(tour, "robot_heading", 0.0)),
        exhibit_audience=own,  # type: ignore[arg-type]
    )


@dataclass(frozen=True, slots=True)
class ActionInterval:
    """One executed action: its agent, tag, source, priority, bounds and outcome."""

    scope: int
    action_id: str
    agent: str
    action: str
    source: str
    priority: int | None
    start: float
    end: float
    outcome: str
    """``complete``, ``cancel``, ``fail``, or ``unfinished`` (the trace ended first)."""
    parent: str | None = None
    exhibit: str | None = None
    by: str | None = None
    reason: str | None = None
    request_t: float | None = None
    planned_t: float | None = None
    resources: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        """Unique in the recording: the action id within its scenario."""
        return f"{self.scope}/{self.action_id}"

    @property
    def duration(self) -> float:
        return self.end - self.start


@dataclass(frozen=True, slots=True)
class Decision:
    """A request that did not simply execute: ``ignore``, ``delay`` or ``delegate``."""

    t: float
    kind: str
    action_id: str
    agent: str
    action: str
    source: str
    reason: str | None = None
    waits_for: str | None = None
    delegate: str | None = None
    exhibit: str | None = None
    until: float | None = None
    """For a delay: when the delayed action started or ended (else the trace's end)."""


@dataclass(frozen=True, slots=True)
class Word:
    t: float
    end: float
    text: str
    offset: int | None = None
    exhibit: str | None = None


@dataclass(frozen=True, slots=True)
class Mark:
    """A speech event that is not a word: start, end, a tag's mark, a pause."""

    t: float
    kind: str
    label: str
    exhibit: str | None = None
    end: float | None = None
    """A pause's end (``since`` + ``pause`` seconds when the trace says when it began)."""


@dataclass(frozen=True, slots=True)
class Span:
    """A tour-level interval: ``exhibit``, ``nav`` (navigation), ``pause``, ``operator``,
    ``question`` (asked → answered) or ``answer`` (its first word, an instant)."""

    kind: str
    label: str
    start: float
    end: float
    outcome: str
    reason: str | None = None


@dataclass(frozen=True, slots=True)
class PoseSample:
    """The base pose in the room frame: x, y (m), heading (deg, 0 = +x, + = left), and the
    torso's turn relative to the base (deg, + = left): the robot faces ``facing``."""

    t: float
    x: float
    y: float
    heading: float
    torso: float = 0.0

    @property
    def facing(self) -> float:
        """Where the robot's front points in the room frame (degrees)."""
        return _wrap(self.heading + self.torso)


@dataclass(frozen=True, slots=True)
class GazeSample:
    """Where the head looks from ``t`` on; ``target`` None: straight ahead (a head pose)."""

    t: float
    origin: Vec3
    target: Vec3 | None
    action: str = ""
    person: Any = None
    approximate: bool = False


@dataclass(frozen=True, slots=True)
class PointSample:
    """What ``arm`` points at from ``t`` on (None: it stopped pointing)."""

    t: float
    arm: str
    origin: Vec3
    target: Vec3 | None
    action: str = ""


@dataclass(frozen=True, slots=True)
class AudienceSample:
    """Where the listeners stand from ``t`` on (they move with the robot in a tour)."""

    t: float
    positions: tuple[Vec3, ...]


@dataclass(frozen=True, slots=True)
class AgentSample:
    """An agent's action and its progress; ``state``: start, progress or the outcome."""

    t: float
    agent: str
    state: str
    action: str | None = None
    action_id: str | None = None
    source: str | None = None
    priority: int | None = None
    progress: float = 0.0

    @property
    def busy(self) -> bool:
        """Still executing ``action`` (a terminal state means the agent let it go)."""
        return self.state in ("start", "progress")


Change = (
    PoseSample
    | GazeSample
    | PointSample
    | AudienceSample
    | AgentSample
    | ActionInterval
    | Decision
    | Span
)
"""What one event changed; the live stream publishes these as they come."""


@dataclass(slots=True)
class Recording:
    """Everything an export writes, derived from one trace."""

    header: TraceEvent | None
    events: list[TraceEvent]
    room: Room
    intervals: list[ActionInterval]
    decisions: list[Decision]
    words: list[Word]
    marks: list[Mark]
    spans: list[Span]
    poses: list[PoseSample]
    gazes: list[GazeSample]
    pointings: list[PointSample]
    agent_samples: list[AgentSample]
    audiences: list[AudienceSample]
    start: float
    end: float

    @property
    def agents(self) -> list[str]:
        """Agents that executed something, in order of first start."""
        seen: dict[str, None] = {}
        for i in sorted(self.intervals, key=lambda i: i.start):
            seen.setdefault(i.agent, None)
        return list(seen)

    @property
    def clock(self) -> str:
        return str((self.header or {}).get("clock", "virtual"))


def event_time(event: Mapping[str, Any], default: float = 0.0) -> float:
    """An event's ``t`` in seconds (a header has none: ``default``)."""
    t = event.get("t")
    if isinstance(t, int | float) and not isinstance(t, bool) and math.isfinite(t):
        return float(t)
    return default


def _centre(points: tuple[Vec3, ...]) -> Vec3:
    """The mean of ``points`` (the origin for none): where "the audience" is."""
    n = len(points) or 1
    return (
        sum(p[0] for p in points) / n,
        sum(p[1] for p in points) / n,
        sum(p[2] for p in points) / n,
    )


def _str_field(event: Mapping[str, Any], key: str) -> str | None:
    """``event[key]`` when it is a string (a trace may omit it or hold anything there)."""
    value = event.get(key)
    return value if isinstance(value, str) else None


def _int_field(event: Mapping[str, Any], key: str) -> int | None:
    """``event[key]`` as an int when it is a number (a priority)."""
    value = event.get(key)
    return int(value) if isinstance(value, int | float) else None


def _vec3(value: Any) -> Vec3 | None:
    if isinstance(value, list | tuple) and len(value) == 3:
        try:
            x, y, z = (float(v) for v in value)
        except (TypeError, ValueError):
            return None
        return (x, y, z)
    return None


def _pose(value: Any) -> tuple[float, float, float | None] | None:
    """``[x, y, heading]`` or ``[x, y]`` or ``{"x":…, "y":…, "heading":…}``."""
    if isinstance(value, Mapping):
        try:
            heading = value.get("heading", value.get("heading_deg"))
            return (
                float(value["x"]),
                float(value["y"]),
                None if heading is None else float(heading),
            )
        except (KeyError, TypeError, ValueError):
            return None
    if isinstance(value, list | tuple) and len(value) in (2, 3):
        try:
            nums = [float(v) for v in value]
        except (TypeError, ValueError):
            return None
        return (nums[0], nums[1], nums[2] if len(nums) == 3 else None)
    return None


def _event_pose(event: Mapping[str, Any], *keys: str) -> tuple[float, float, float | None] | None:
    for key in keys:
        if key in event:
            pose = _pose(event[key])
            if pose is not None:
                return pose
    if "x" in event and "y" in event:
        return _pose(event)
    return None


def _wrap(angle: float) -> float:
    a = math.fmod(angle, 360.0)
    if a <= -180.0:
        a += 360.0
    elif a > 180.0:
        a -= 360.0
    return a


def _params(action: str) -> list[str]:
    if ":" not in action:
        return []
    return [p.strip() for p in action.split(":", 1)[1].split(";")]


def _kind(action: str) -> str:
    return action.split(":", 1)[0]


@dataclass(slots=True)
class _Open:
    start: TraceEvent
    t: float
    scope: int
    request_t: float | None
    planned_t: float | None
    exhibit: str | None
    last_progress: float = 0.0
    heading_from: float | None = None
    heading_to: float | None = None


@dataclass(slots=True)
class _Nav:
    t: float
    label: str
    origin: tuple[float, float, float]
    goal: tuple[float, float, float | None] | None


class RecordingBuilder:
    """Feed trace events in order (:meth:`feed`), then :meth:`finish`.

    ``room`` supplies positions for traces that do not record their targets.
    """

    def __init__(self, room: Room | None = None) -> None:
        self.room = room if room is not None else Room()
        self.header: TraceEvent | None = None
        self.events: list[TraceEvent] = []
        self._scope = 0
        self._requests: dict[tuple[int, str], TraceEvent] = {}
        self._open: dict[tuple[int, str], _Open] = {}
        self._delays: dict[tuple[int, str], int] = {}
        self.intervals: list[ActionInterval] = []
        self.decisions: list[Decision] = []
        self.words: list[Word] = []
        self.marks: list[Mark] = []
        self.spans: list[Span] = []
        self.agent_samples: list[AgentSample] = []
        x, y, _ = self.room.robot_start
        self.pose = PoseSample(0.0, x, y, 0.0, 0.0)
        self.poses: list[PoseSample] = [self.pose]
        self.gaze: GazeSample | None = None
        self.gazes: list[GazeSample] = []
        self.pointing: dict[str, PointSample] = {}
        self.pointings: list[PointSample] = []
        self.audience: tuple[Vec3, ...] = self.room.audience
        self.audiences: list[AudienceSample] = []
        self._word_open: tuple[float, str, int | None, str | None] | None = None
        self._exhibit_open: tuple[float, str] | None = None
        self._nav: _Nav | None = None
        self._pause_open: float | None = None
        self._question_open: tuple[float, str] | None = None
        self._first_t: float | None = None
        self._last_t = 0.0

    # ----------------------------------------------------------------- geometry

    def head(self) -> Vec3:
        return (self.pose.x, self.pose.y, HEAD_HEIGHT)

    def shoulder(self, arm: str) -> Vec3:
        side = ARM_SIDE if "left" in arm else -ARM_SIDE
        h = math.radians(self.pose.facing)
        return (
            self.pose.x - side * math.sin(h),
            self.pose.y + side * math.cos(h),
            SHOULDER_HEIGHT,
        )

    def _audience_centre(self) -> Vec3:
        return _centre(self.audience)

    def _move_audience(self, t: float, exhibit: str | None) -> list[Change]:
        """The listeners follow the robot to where it now stands."""
        positions = self.room.audience_at(self.pose.x, self.pose.y, self.pose.heading, exhibit)
        if positions == self.audience:
            return []
        self.audience = positions
        sample = AudienceSample(t, positions)
        self.audiences.append(sample)
        return [sample]

    def _bearing(self, p: Vec3) -> float:
        return math.degrees(math.atan2(p[1] - self.pose.y, p[0] - self.pose.x))

    def resolve_target(self, target: str, start: Mapping[str, Any]) -> tuple[Vec3 | None, bool]:
        """A look/point target as a room-frame point, and whether it is a guess."""
        recorded = _vec3(start.get("target"))
        if recorded is not None:
            return recorded, False
        if target == "audience":
            return self._audience_centre(), False
        if target == "listener":
            person = start.get("person")
            if isinstance(person, int) and 0 <= person < len(self.audience):
                return self.audience[person], False
            return self._audience_centre(), True
        parts = target.split(",")
        if len(parts) == 3:
            try:
                x, y, z = (float(p) for p in parts)
                return (x, y, z), False
            except ValueError:
                pass
        if target in self.room.exhibits:
            return self.room.exhibits[target], False
        return None, True

    def _turn_heading(self, target: str, start: Mapping[str, Any]) -> float | None:
        heading = start.get("heading")
        if isinstance(heading, int | float) and not isinstance(heading, bool):
            return float(heading)
        if target == "audience":  # in the robot's frame, as the controller computes it
            return _wrap(self._bearing(self._audience_centre()) - self.pose.heading)
        try:
            return float(target)
        except ValueError:
            pass
        if target in self.room.exhibits:
            return _wrap(self._bearing(self.room.exhibits[target]) - self.pose.heading)
        return None

    # ----------------------------------------------------------------- feeding

    def feed(self, event: TraceEvent) -> list[Change]:
        """Take one event; return what it changed (empty for most events)."""
        kind = str(event.get("event", ""))
        if kind == "header":
            self.header = event
            self.events.append(event)
            return []
        t = event_time(event, self._last_t)
        self._last_t = max(self._last_t, t)
        if self._first_t is None:
            self._first_t = t
            self.pose = replace(self.pose, t=t)
            self.poses[0] = self.pose
        self.events.append(event)
        if kind in TOUR_EVENTS:
            return self._tour(kind, t, event)
        if kind.startswith("speech_"):
            self._speech(kind, t, event)
            return []
        aid = event.get("action_id")
        if aid is None:
            if kind == "done":
                self._scope += 1
            return []
        key = (self._scope, str(aid))
        exhibit = _str_field(event, "exhibit")
        if exhibit is None and self._exhibit_open is not None:
            exhibit = self._exhibit_open[1] or None
        if kind == "request":
            self._requests[key] = event
            return []
        if kind in ("ignore", "delay", "delegate"):
            return [self._decision(kind, t, event, exhibit)]
        if kind == "start":
            return self._start(key, t, event, exhibit)
        if kind == "progress":
            return self._progress(key, t, event)
        if kind in _TERMINAL:
            return self._end(key, t, kind, event)
        return []

    def _decision(self, kind: str, t: float, e: TraceEvent, exhibit: str | None) -> Decision:
        d = Decision(
            t=t,
            kind=kind,
            action_id=str(e.get("action_id")),
            agent=str(e.get("agent", "")),
            action=str(e.get("action", "")),
            source=str(e.get("source", "scenario")),
            reason=_str_field(e, "reason"),
            waits_for=_str_field(e, "waits_for"),
            delegate=_str_field(e, "delegate"),
            exhibit=exhibit,
        )
        if kind == "delay":
            self._delays[(self._scope, d.action_id)] = len(self.decisions)
        self.decisions.append(d)
        return d

    def _close_delay(self, key: tuple[int, str], t: float) -> None:
        index = self._delays.pop(key, None)
        if index is not None:
            self.decisions[index] = replace(self.decisions[index], until=t)

    def _start(
        self, key: tuple[int, str], t: float, e: TraceEvent, exhibit: str | None
    ) -> list[Change]:
        request = self._requests.get(key, {})
        self._close_delay(key, t)
        planned = request.get("planned_t", e.get("planned_t"))
        op = _Open(
            start=e,
            t=t,
            scope=key[0],
            request_t=event_time(request) if request else None,
            planned_t=float(planned) if isinstance(planned, int | float) else None,
            exhibit=exhibit,
        )
        self._open[key] = op
        changes: list[Change] = [self._agent_sample(t, e, "start", 0.0)]
        action = str(e.get("action", ""))
        kind, params = _kind(action), _params(action)
        resources = [str(r) for r in e.get("resources", []) if isinstance(r, str)]
        if kind == "turn" and params:
            op.heading_from = self.pose.torso
            op.heading_to = self._turn_heading(params[0], e)
        elif kind == "look" and params:
            target, approx = self.resolve_target(params[0], e)
            changes.append(self._set_gaze(t, target, action, e.get("person"), approx))
        elif kind == "point" and len(params) >= 2:
            arm = str(e.get("agent") or params[0])
            target, _ = self.resolve_target(params[1], e)
            changes.append(self._set_point(t, arm, target, action))
        elif kind in ("pose", "anim"):
            if "head" in resources and self.gaze is not None and self.gaze.target is not None:
                changes.append(self._set_gaze(t, None, action, None, False))
            for arm in sorted(self.pointing):
                if arm in resources and self.pointing[arm].target is not None:
                    changes.append(self._set_point(t, arm, None, action))
        return changes

    def _progress(self, key: tuple[int, str], t: float, e: TraceEvent) -> list[Change]:
        op = self._open.get(key)
        value = e.get("progress")
        progress = float(value) if isinstance(value, int | float) else 0.0
        changes: list[Change] = [self._agent_sample(t, e, "progress", progress)]
        if op is not None:
            op.last_progress = progress
            turned = self._turn_to(op, t, progress)
            if turned:
                changes.extend(turned)
        return changes

    def _turn_to(self, op: _Open, t: float, fraction: float) -> list[Change]:
        if op.heading_from is None or op.heading_to is None:
            return []
        f = min(1.0, max(0.0, fraction))
        torso = _wrap(op.heading_from + _wrap(op.heading_to - op.heading_from) * f)
        return self._set_pose(t, self.pose.x, self.pose.y, self.pose.heading, torso)

    def _end(self, key: tuple[int, str], t: float, kind: str, e: TraceEvent) -> list[Change]:
        self._close_delay(key, t)
        self._requests.pop(key, None)
        op = self._open.pop(key, None)
        if op is None:  # cancelled while pending or delayed: no interval
            return []
        changes: list[Change] = []
        if kind == "complete":
            changes.extend(self._turn_to(op, t, 1.0))
        changes.append(
            self._agent_sample(t, e, kind, op.last_progress if kind != "complete" else 1.0)
        )
        interval = self._interval(op, t, kind, e)
        self.intervals.append(interval)
        changes.append(interval)
        return changes

    def _interval(
        self, op: _Open, t: float, outcome: str, end: Mapping[str, Any]
    ) -> ActionInterval:
        s = op.start
        return ActionInterval(
            scope=op.scope,
            action_id=str(s.get("action_id")),
            agent=str(s.get("agent", "")),
            action=str(s.get("action", "")),
            source=str(s.get("source", "scenario")),
            priority=_int_field(s, "priority"),
            start=op.t,
            end=max(op.t, t),
            outcome=outcome,
            parent=_str_field(s, "parent"),
            exhibit=op.exhibit,
            by=_str_field(end, "by"),
            reason=_str_field(end, "reason"),
            request_t=op.request_t,
            planned_t=op.planned_t,
            resources=tuple(str(r) for r in s.get("resources", []) if isinstance(r, str)),
        )

    def _agent_sample(
        self, t: float, e: Mapping[str, Any], state: str, progress: float
    ) -> AgentSample:
        sample = AgentSample(
            t=t,
            agent=str(e.get("agent", "")),
            state=state,
            action=str(e.get("action", "")),
            action_id=str(e.get("action_id")),
            source=_str_field(e, "source"),
            priority=_int_field(e, "priority"),
            progress=progress,
        )
        self.agent_samples.append(sample)
        return sample

    def _set_pose(
        self, t: float, x: float, y: float, heading: float, torso: float | None = None
    ) -> list[Change]:
        torso = self.pose.torso if torso is None else torso
        if (x, y, heading, torso) == (self.pose.x, self.pose.y, self.pose.heading, self.pose.torso):
            return []
        self.pose = PoseSample(t, x, y, heading, torso)
        self.poses.append(self.pose)
        changes: list[Change] = [self.pose]
        for arm, p in sorted(self.pointing.items()):  # the shoulders move with the torso
            if p.target is not None:
                changes.append(self._set_point(t, arm, p.target, p.action))
        return changes

    def _set_gaze(
        self, t: float, target: Vec3 | None, action: str, person: Any, approx: bool
    ) -> GazeSample:
        self.gaze = GazeSample(t, self.head(), target, action, person, approx)
        self.gazes.append(self.gaze)
        return self.gaze

    def _set_point(self, t: float, arm: str, target: Vec3 | None, action: str) -> PointSample:
        sample = PointSample(t, arm, self.shoulder(arm), target, action)
        self.pointing[arm] = sample
        self.pointings.append(sample)
        return sample

    # ----------------------------------------------------------------- speech and tour

    def _close_word(self, t: float) -> None:
        if self._word_open is not None:
            start, text, offset, exhibit = self._word_open
            self.words.append(Word(start, max(start, t), text, offset, exhibit))
            self._word_open = None

    def _speech(self, kind: str, t: float, e: TraceEvent) -> None:
        exhibit = _str_field(e, "exhibit")
        if kind == "speech_mark" and e.get("mark") == "word":
            self._close_word(t)
            offset = e.get("offset")
            self._word_open = (
                t,
                str(e.get("text", "")),
                offset if isinstance(offset, int) else None,
                exhibit,
            )
            return
        if kind == "speech_mark":
            mark = str(e.get("mark", ""))
            if mark != "pause":
                self.marks.append(Mark(t, "mark", mark, exhibit))
                return
            since = e.get("since")  # a live pause is written when known, begun at 'since'
            begun = float(since) if isinstance(since, int | float) and since <= t else t
            seconds = e.get("pause")
            end = begun + float(seconds) if isinstance(seconds, int | float) else None
            self._close_word(begun)
            self.marks.append(Mark(begun, "pause", f"pause {seconds}", exhibit, end))
            return
        self._close_word(t)
        self.marks.append(Mark(t, kind, kind, exhibit))

    def _tour(self, kind: str, t: float, e: TraceEvent) -> list[Change]:
        changes: list[Change] = []
        if kind in ("tour_start", "exhibit_start"):
            pose = _event_pose(e, "pose", "robot_start")
            if pose is not None:
                heading = pose[2] if pose[2] is not None else self.pose.heading
                changes.extend(self._set_pose(t, pose[0], pose[1], heading))
                exhibit = _str_field(e, "exhibit")
                changes.extend(self._move_audience(t, exhibit))
        if kind == "exhibit_start":
            self._close_exhibit(t, "presented", None, changes)
            self._exhibit_open = (t, str(e.get("exhibit", "")))
        elif kind == "exhibit_done":
            if self._exhibit_open is None:  # done without a start (skipped): an instant
                self._exhibit_open = (t, str(e.get("exhibit", "")))
            outcome = str(e.get("outcome", "presented"))
            self._close_exhibit(t, outcome, e.get("reason"), changes)
        elif kind == "nav_start":
            start = _event_pose(e, "start")
            if start is not None:
                heading = start[2] if start[2] is not None else self.pose.heading
                changes.extend(self._set_pose(t, start[0], start[1], heading))
            goal = _event_pose(e, "goal", "to", "stand", "target", "pose")
            label = str(e.get("exhibit") or e.get("to_exhibit") or "")
            self._nav = _Nav(t, label, (self.pose.x, self.pose.y, self.pose.heading), goal)
        elif kind == "nav_progress":
            changes.extend(self._nav_pose(t, e, final=False))
        elif kind in ("nav_done", "nav_fail"):
            changes.extend(self._nav_pose(t, e, final=kind == "nav_done"))
            exhibit = _str_field(e, "exhibit")
            changes.extend(self._move_audience(t, exhibit if kind == "nav_done" else None))
            if self._nav is not None:
                span = Span(
                    "nav",
                    self._nav.label,
                    self._nav.t,
                    t,
                    "done" if kind == "nav_done" else "fail",
                    _str_field(e, "reason"),
                )
                self.spans.append(span)
                changes.append(span)
                self._nav = None
        elif kind == "pause":
            self._pause_open = t
        elif kind == "resume" and self._pause_open is not None:
            span = Span("pause", "paused", self._pause_open, t, "resumed")
            self.spans.append(span)
            changes.append(span)
            self._pause_open = None
        elif kind == "question":
            person = e.get("person")
            text = str(e.get("text", ""))
            self._question_open = (t, f"{person}: {text}" if person is not None else text)
        elif kind == "answer":
            text = str(e.get("text", ""))
            reason = _str_field(e, "reason")
            if self._question_open is not None:
                qt, label = self._question_open
                outcome = "answered" if text else "not answered"
                span = Span("question", label, qt, t, outcome, reason)
                self.spans.append(span)
                changes.append(span)
                self._question_open = None
            if text:
                span = Span("answer", text, t, t, str(e.get("source", "")), reason)
                self.spans.append(span)
                changes.append(span)
        elif kind == "operator":
            command = str(e.get("command", e.get("text", "")))
            span = Span("operator", command, t, t, str(e.get("result", e.get("source", ""))))
            self.spans.append(span)
            changes.append(span)
        return changes

    def _nav_pose(self, t: float, e: TraceEvent, *, final: bool) -> list[Change]:
        pose = _event_pose(e, "pose", "at", "position")
        nav = self._nav
        if pose is None and nav is not None and nav.goal is not None:
            value = e.get("progress")
            fraction = 1.0 if final else float(value) if isinstance(value, int | float) else None
            if fraction is not None:
                ox, oy, _oh = nav.origin
                gx, gy, gh = nav.goal
                f = min(1.0, max(0.0, fraction))
                heading = gh if gh is not None and f >= 1.0 else self.pose.heading
                if f < 1.0 and (gx, gy) != (ox, oy):
                    heading = math.degrees(math.atan2(gy - oy, gx - ox))
                pose = (ox + (gx - ox) * f, oy + (gy - oy) * f, heading)
        if pose is None:
            return []
        return self._set_pose(
            t, pose[0], pose[1], pose[2] if pose[2] is not None else self.pose.heading
        )

    def _close_exhibit(self, t: float, outcome: str, reason: Any, changes: list[Change]) -> None:
        if self._exhibit_open is None:
            return
        start, ex = self._exhibit_open
        span = Span("exhibit", ex, start, t, outcome, reason if isinstance(reason, str) else None)
        self.spans.append(span)
        changes.append(span)
        self._exhibit_open = None

    # ----------------------------------------------------------------- the end

    def finish(self) -> Recording:
        """Close what is still open at the trace's last time and return the recording."""
        end = self._last_t
        self._close_word(end)
        for op in list(self._open.values()):
            self.intervals.append(self._interval(op, end, "unfinished", {}))
        self._open.clear()
        for key in list(self._delays):
            self._close_delay(key, end)
        changes: list[Change] = []
        self._close_exhibit(end, "unfinished", None, changes)
        if self._nav is not None:
            self.spans.append(Span("nav", self._nav.label, self._nav.t, end, "unfinished"))
        if self._pause_open is not None:
            self.spans.append(Span("pause", "paused", self._pause_open, end, "unfinished"))
        if self._question_open is not None:
            qt, label = self._question_open
            self.spans.append(Span("question", label, qt, end, "unanswered"))
        self.intervals.sort(key=lambda i: (i.start, i.end, i.key))
        return Recording(
            header=self.header,
            events=self.events,
            room=self.room,
            intervals=self.intervals,
            decisions=self.decisions,
            words=self.words,
            marks=self.marks,
            spans=sorted(self.spans, key=lambda s: (s.start, s.end)),
            poses=self.poses,
            gazes=self.gazes,
            pointings=self.pointings,
            agent_samples=self.agent_samples,
            audiences=self.audiences,
            start=self._first_t if self._first_t is not None else 0.0,
            end=end,
        )


def build_recording(events: Iterable[TraceEvent], room: Room | None = None) -> Recording:
    """The whole pure step: a trace (with or without a header) as a :class:`Recording`."""
    builder = RecordingBuilder(room)
    for e in events:
        builder.feed(e)
    return builder.finish()
