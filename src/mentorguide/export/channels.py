"""The Foxglove channel layout, shared by the MCAP file and the live WebSocket stream.

One trace event and what it changed (:class:`~mentorguide.export.model.Change`) become
JSON messages on these topics (log time = trace time, in nanoseconds):

========================== ========================= =====================================
topic                      schema                    what it holds
========================== ========================= =====================================
``/mentorguide/events``    ``mentorguide.TraceEvent`` every trace event, as written
``/mentorguide/speech``    ``mentorguide.Speech``     speech start/end, every word, mark, pause
``/mentorguide/agents/A``  ``mentorguide.AgentState`` agent A's action, state and progress
``/mentorguide/tour``      ``mentorguide.TourEvent``  tour, navigation and exhibit events
``/mentorguide/log``       ``foxglove.Log``           decisions as log lines (ignore, delay…)
``/tf``                    ``foxglove.FrameTransform`` ``room`` → ``base_link`` (base pose),
                                                     ``base_link`` → ``torso`` (its turn)
``/mentorguide/scene``     ``foxglove.SceneUpdate``   robot body, exhibits, audience, gaze
                                                     and pointing lines for the 3D panel
========================== ========================= =====================================

The ``foxglove.*`` schemas are the JSON-schema form of Foxglove's own message types
(written here from their published field lists), so Foxglove's 3D, Log and Plot panels
understand them without configuration.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from mentorguide.export.model import (
    TOUR_EVENTS,
    ActionInterval,
    AgentSample,
    AudienceSample,
    Change,
    Decision,
    GazeSample,
    PointSample,
    PoseSample,
    Room,
    Span,
    event_time,
)
from mentorguide.trace import TraceEvent

__all__ = [
    "AGENTS_PREFIX",
    "EVENTS",
    "FIXED_TOPICS",
    "LOG",
    "SCENE",
    "SCHEMAS",
    "SPEECH",
    "TF",
    "TOUR",
    "ChannelMapper",
    "ChannelMessage",
    "agent_payload",
    "agent_topic",
    "schema_of",
    "speech_payload",
    "to_ns",
]

EVENTS = "/mentorguide/events"
SPEECH = "/mentorguide/speech"
TOUR = "/mentorguide/tour"
LOG = "/mentorguide/log"
TF = "/tf"
SCENE = "/mentorguide/scene"
AGENTS_PREFIX = "/mentorguide/agents/"

ROOM_FRAME = "room"
BASE_FRAME = "base_link"
TORSO_FRAME = "torso"


def agent_topic(agent: str) -> str:
    return AGENTS_PREFIX + agent


def to_ns(t: float, base_ns: int = 0) -> int:
    """Trace seconds as integer nanoseconds after ``base_ns`` (never negative)."""
    return max(0, base_ns + round(t * 1_000_000_000))


# ---------------------------------------------------------------------- schemas

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}
_VEC3 = {
    "type": "object",
    "title": "foxglove.Vector3",
    "properties": {k: {"type": "number"} for k in ("x", "y", "z")},
}
_POINT3 = {**_VEC3, "title": "foxglove.Point3"}
_QUAT = {
    "type": "object",
    "title": "foxglove.Quaternion",
    "properties": {k: {"type": "number"} for k in ("x", "y", "z", "w")},
}
_POSE = {
    "type": "object",
    "title": "foxglove.Pose",
    "properties": {"position": _VEC3, "orientation": _QUAT},
}
_COLOR = {
    "type": "object",
    "title": "foxglove.Color",
    "properties": {k: {"type": "number", "minimum": 0, "maximum": 1} for k in ("r", "g", "b", "a")},
}


def _obj(title: str, **properties: Any) -> dict[str, Any]:
    return {"type": "object", "title": title, "properties": properties}


def _arr(items: Any) -> dict[str, Any]:
    return {"type": "array", "items": items}


_NUM = {"type": "number"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}
_INT = {"type": "integer"}

_LINE = _obj(
    "foxglove.LinePrimitive",
    type=_INT,
    pose=_POSE,
    thickness=_NUM,
    scale_invariant=_BOOL,
    points=_arr(_POINT3),
    color=_COLOR,
    colors=_arr(_COLOR),
    indices=_arr(_INT),
)
_SPHERE = _obj("foxglove.SpherePrimitive", pose=_POSE, size=_VEC3, color=_COLOR)
_CUBE = _obj("foxglove.CubePrimitive", pose=_POSE, size=_VEC3, color=_COLOR)
_CYLINDER = _obj(
    "foxglove.CylinderPrimitive",
    pose=_POSE,
    size=_VEC3,
    bottom_scale=_NUM,
    top_scale=_NUM,
    color=_COLOR,
)
_ARROW = _obj(
    "foxglove.ArrowPrimitive",
    pose=_POSE,
    shaft_length=_NUM,
    shaft_diameter=_NUM,
    head_length=_NUM,
    head_diameter=_NUM,
    color=_COLOR,
)
_TEXT = _obj(
    "foxglove.TextPrimitive",
    pose=_POSE,
    billboard=_BOOL,
    font_size=_NUM,
    scale_invariant=_BOOL,
    color=_COLOR,
    text=_STR,
)
_ENTITY = _obj(
    "foxglove.SceneEntity",
    timestamp=_TIME,
    frame_id=_STR,
    id=_STR,
    lifetime=_TIME,
    frame_locked=_BOOL,
    metadata=_arr(_obj("foxglove.KeyValuePair", key=_STR, value=_STR)),
    arrows=_arr(_ARROW),
    cubes=_arr(_CUBE),
    spheres=_arr(_SPHERE),
    cylinders=_arr(_CYLINDER),
    lines=_arr(_LINE),
    triangles=_arr({"type": "object"}),
    texts=_arr(_TEXT),
    models=_arr({"type": "object"}),
)

SCHEMAS: dict[str, dict[str, Any]] = {
    "mentorguide.TraceEvent": {
        "type": "object",
        "title": "mentorguide.TraceEvent",
        "description": "One trace event (SPEC §7), as written to the JSONL trace",
        "properties": {"t": _NUM, "event": _STR, "agent": _STR, "action_id": _STR, "action": _STR},
        "required": ["event"],
        "additionalProperties": True,
    },
    "mentorguide.Speech": _obj(
        "mentorguide.Speech",
        t=_NUM,
        kind=_STR,
        text=_STR,
        offset=_INT,
        exhibit=_STR,
    ),
    "mentorguide.AgentState": _obj(
        "mentorguide.AgentState",
        t=_NUM,
        agent=_STR,
        current=_STR,
        action=_STR,
        action_id=_STR,
        state=_STR,
        busy=_BOOL,
        progress=_NUM,
        source=_STR,
        priority=_INT,
    ),
    "mentorguide.TourEvent": {
        "type": "object",
        "title": "mentorguide.TourEvent",
        "properties": {"t": _NUM, "event": _STR, "exhibit": _STR, "outcome": _STR},
        "additionalProperties": True,
    },
    "foxglove.Log": _obj(
        "foxglove.Log",
        timestamp=_TIME,
        level=_INT,
        message=_STR,
        name=_STR,
        file=_STR,
        line=_INT,
    ),
    "foxglove.FrameTransform": _obj(
        "foxglove.FrameTransform",
        timestamp=_TIME,
        parent_frame_id=_STR,
        child_frame_id=_STR,
        translation=_VEC3,
        rotation=_QUAT,
    ),
    "foxglove.SceneUpdate": _obj(
        "foxglove.SceneUpdate",
        deletions=_arr(_obj("foxglove.SceneEntityDeletion", timestamp=_TIME, type=_INT, id=_STR)),
        entities=_arr(_ENTITY),
    ),
}
"""JSON schemas by schema name (each ``title`` is its name)."""

FIXED_TOPICS: dict[str, str] = {
    EVENTS: "mentorguide.TraceEvent",
    SPEECH: "mentorguide.Speech",
    TOUR: "mentorguide.TourEvent",
    LOG: "foxglove.Log",
    TF: "foxglove.FrameTransform",
    SCENE: "foxglove.SceneUpdate",
}
"""Every topic but the per-agent ones, with its schema name."""


def schema_of(topic: str) -> str:
    """The schema name of a topic (per-agent topics: ``mentorguide.AgentState``)."""
    if topic.startswith(AGENTS_PREFIX):
        return "mentorguide.AgentState"
    return FIXED_TOPICS[topic]


@dataclass(frozen=True, slots=True)
class ChannelMessage:
    topic: str
    log_time: int
    """Nanoseconds (trace time plus the recording's base)."""
    payload: dict[str, Any]

    def data(self) -> bytes:
        return json.dumps(self.payload, ensure_ascii=False, separators=(",", ":")).encode()


# ---------------------------------------------------------------------- messages


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _v(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _yaw(deg: float) -> dict[str, float]:
    h = math.radians(deg) / 2.0
    return {"x": 0.0, "y": 0.0, "z": math.sin(h), "w": math.cos(h)}


def _at(x: float, y: float, z: float, yaw: float = 0.0) -> dict[str, Any]:
    return {"position": _v(x, y, z), "orientation": _yaw(yaw)}


def _rgba(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


_GAZE = _rgba(0.2, 0.6, 1.0, 0.9)
_POINT = _rgba(1.0, 0.55, 0.1, 0.95)
_EXHIBIT = _rgba(0.3, 0.8, 0.4, 0.9)
_LISTENER = _rgba(0.85, 0.85, 0.85, 0.8)
_BODY = _rgba(0.55, 0.6, 0.7, 0.9)

_LEVEL = {"DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4}


def _entity(ns: int, id_: str, frame: str = ROOM_FRAME, **fields: Any) -> dict[str, Any]:
    entity: dict[str, Any] = {
        "timestamp": _stamp(ns),
        "frame_id": frame,
        "id": id_,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": frame != ROOM_FRAME,
        "metadata": [],
        "arrows": [],
        "cubes": [],
        "spheres": [],
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    }
    entity.update(fields)
    return entity


def _line(
    a: tuple[float, float, float], b: tuple[float, float, float], color: dict[str, float]
) -> dict[str, Any]:
    return {
        "type": 0,
        "pose": _at(0, 0, 0),
        "thickness": 0.03,
        "scale_invariant": False,
        "points": [_v(*a), _v(*b)],
        "color": color,
        "colors": [],
        "indices": [],
    }


def _sphere(p: tuple[float, float, float], size: float, color: dict[str, float]) -> dict[str, Any]:
    return {"pose": _at(*p), "size": _v(size, size, size), "color": color}


def _cylinder(
    z: float, diameter: float, height: float, color: dict[str, float], top_scale: float = 1.0
) -> dict[str, Any]:
    """An upright cylinder on the frame's axis, centred ``z`` m up (a body part)."""
    return {
        "pose": _at(0, 0, z),
        "size": _v(diameter, diameter, height),
        "bottom_scale": 1.0,
        "top_scale": top_scale,
        "color": color,
    }


def _text(p: tuple[float, float, float], text: str) -> dict[str, Any]:
    return {
        "pose": _at(*p),
        "billboard": True,
        "font_size": 14.0,
        "scale_invariant": True,
        "color": _rgba(1, 1, 1),
        "text": text,
    }


class ChannelMapper:
    """Turns events and their changes into :class:`ChannelMessage` s.

    ``base_ns`` is added to every log time (0 for a virtual-clock trace).
    """

    def __init__(self, room: Room, base_ns: int = 0) -> None:
        self.room = room
        self.base_ns = base_ns
        self._opened = False
        self._listeners: tuple[tuple[float, float, float], ...] = ()

    @property
    def opened(self) -> bool:
        """Whether the static scene went out already."""
        return self._opened

    def ns(self, t: float) -> int:
        return to_ns(t, self.base_ns)

    def opening(self, t: float, pose: PoseSample) -> list[ChannelMessage]:
        """The static scene (room, exhibits, audience, robot body) and the first pose."""
        ns = self.ns(t)
        entities = self._robot(ns)
        for ex, p in self.room.exhibits.items():
            label = self.room.titles.get(ex, ex)
            entities.append(
                _entity(
                    ns,
                    f"exhibit/{ex}",
                    spheres=[_sphere(p, 0.25, _EXHIBIT)],
                    texts=[_text((p[0], p[1], p[2] + 0.35), label)],
                    metadata=[{"key": "exhibit", "value": ex}],
                )
            )
        entities.append(_audience(ns, self._listeners or self.room.audience))
        self._opened = True
        return [
            _scene(ns, entities),
            *self._tf(ns, pose),
        ]

    def _robot(self, ns: int) -> list[dict[str, Any]]:
        """The wheeled base in ``base_link``; the torso, head and a front arrow in ``torso``."""
        base = _entity(
            ns,
            "robot/base",
            frame=BASE_FRAME,
            cylinders=[_cylinder(0.15, 0.6, 0.3, _rgba(0.35, 0.35, 0.4, 0.9))],
        )
        torso = _entity(
            ns,
            "robot",
            frame=TORSO_FRAME,
            cylinders=[_cylinder(0.75, 0.45, 0.9, _BODY, top_scale=0.8)],
            spheres=[_sphere((0.0, 0.0, 1.45), 0.28, _BODY)],
            arrows=[
                {
                    "pose": _at(0.0, 0.0, 0.3),
                    "shaft_length": 0.5,
                    "shaft_diameter": 0.05,
                    "head_length": 0.15,
                    "head_diameter": 0.12,
                    "color": _rgba(1.0, 0.3, 0.3),
                }
            ],
            texts=[_text((0.0, 0.0, 1.9), "MENTOR-1")],
        )
        return [base, torso]

    def _tf(self, ns: int, pose: PoseSample) -> list[ChannelMessage]:
        """``room`` → ``base_link`` (the base pose) and ``base_link`` → ``torso`` (the turn)."""
        return [
            ChannelMessage(
                TF,
                ns,
                {
                    "timestamp": _stamp(ns),
                    "parent_frame_id": parent,
                    "child_frame_id": child,
                    "translation": _v(x, y, 0.0),
                    "rotation": _yaw(yaw),
                },
            )
            for parent, child, x, y, yaw in (
                (ROOM_FRAME, BASE_FRAME, pose.x, pose.y, pose.heading),
                (BASE_FRAME, TORSO_FRAME, 0.0, 0.0, pose.torso),
            )
        ]

    def messages(
        self, event: TraceEvent, changes: list[Change], *, pose: PoseSample
    ) -> list[ChannelMessage]:
        """Every message one event makes (the static scene first, once)."""
        kind = str(event.get("event", ""))
        t = event_time(event)
        ns = self.ns(t)
        out: list[ChannelMessage] = []
        if not self._opened and kind != "header":
            out.extend(self.opening(t, pose))
        out.append(ChannelMessage(EVENTS, ns, {"t": t, **event}))
        speech = speech_payload(event, t)
        if speech is not None:
            out.append(ChannelMessage(SPEECH, ns, speech))
        if kind in TOUR_EVENTS:
            out.append(ChannelMessage(TOUR, ns, dict(event)))
        line = _log_line(event)
        if line is not None:
            level, text = line
            out.append(
                ChannelMessage(
                    LOG,
                    ns,
                    {
                        "timestamp": _stamp(ns),
                        "level": _LEVEL[level],
                        "message": text,
                        "name": str(event.get("agent") or "tour"),
                        "file": "",
                        "line": 0,
                    },
                )
            )
        for change in changes:
            out.extend(self._change(ns, change))
        return out

    def _change(self, ns: int, change: Change) -> list[ChannelMessage]:
        if isinstance(change, AgentSample):
            return [ChannelMessage(agent_topic(change.agent), ns, agent_payload(change))]
        if isinstance(change, PoseSample):
            return self._tf(ns, change)
        if isinstance(change, AudienceSample):
            self._listeners = change.positions
            return [_scene(ns, [_audience(ns, change.positions)])]
        if isinstance(change, GazeSample):
            return [self._gaze(ns, change)]
        if isinstance(change, PointSample):
            return [self._point(ns, change)]
        if isinstance(change, ActionInterval | Decision | Span):
            return []  # already on /mentorguide/events and /mentorguide/log
        return []  # pragma: no cover

    def _gaze(self, ns: int, g: GazeSample) -> ChannelMessage:
        if g.target is None:
            return _scene(ns, deleted="gaze")
        meta = [{"key": "action", "value": g.action}]
        if g.person is not None:
            meta.append({"key": "person", "value": str(g.person)})
        if g.approximate:
            meta.append({"key": "approximate", "value": "true"})
        return _scene(
            ns,
            [
                _entity(
                    ns,
                    "gaze",
                    lines=[_line(g.origin, g.target, _GAZE)],
                    spheres=[_sphere(g.target, 0.1, _GAZE)],
                    metadata=meta,
                )
            ],
        )

    def _point(self, ns: int, p: PointSample) -> ChannelMessage:
        id_ = f"point/{p.arm}"
        if p.target is None:
            return _scene(ns, deleted=id_)
        return _scene(
            ns,
            [
                _entity(
                    ns,
                    id_,
                    lines=[_line(p.origin, p.target, _POINT)],
                    metadata=[{"key": "action", "value": p.action}],
                )
            ],
        )


def _scene(
    ns: int, entities: list[dict[str, Any]] | None = None, deleted: str | None = None
) -> ChannelMessage:
    """One ``foxglove.SceneUpdate``: ``entities`` added or replaced (same id), or the
    entity ``deleted`` removed (a head or arm that stopped aiming)."""
    return ChannelMessage(
        SCENE,
        ns,
        {
            "deletions": [] if deleted is None else [_deletion(ns, deleted)],
            "entities": entities or [],
        },
    )


def _audience(ns: int, positions: tuple[tuple[float, float, float], ...]) -> dict[str, Any]:
    return _entity(
        ns,
        "audience",
        spheres=[_sphere(p, 0.22, _LISTENER) for p in positions],
        texts=[_text((p[0], p[1], p[2] + 0.3), f"listener {i}") for i, p in enumerate(positions)],
    )


def _deletion(ns: int, id_: str) -> dict[str, Any]:
    return {"timestamp": _stamp(ns), "type": 0, "id": id_}


def agent_payload(s: AgentSample) -> dict[str, Any]:
    """An agent's state as a message: ``current`` is its action, or ``idle``."""
    payload: dict[str, Any] = {
        "t": s.t,
        "agent": s.agent,
        "current": (s.action or "") if s.busy else "idle",
        "action": s.action or "",
        "action_id": s.action_id or "",
        "state": s.state,
        "busy": s.busy,
        "progress": s.progress,
        "source": s.source or "",
    }
    if s.priority is not None:
        payload["priority"] = s.priority
    return payload


def speech_payload(event: Mapping[str, Any], t: float) -> dict[str, Any] | None:
    """A speech event as a message (``kind`` word, pause, mark, speech_start/end)."""
    kind = str(event.get("event", ""))
    if not kind.startswith("speech_"):
        return None
    payload: dict[str, Any] = {"t": t}
    if kind == "speech_mark":
        mark = str(event.get("mark", ""))
        payload["kind"] = mark if mark in ("word", "pause") else "mark"
        payload["text"] = str(event.get("text", "") if mark == "word" else event.get("pause", mark))
    else:
        payload["kind"] = kind
        payload["text"] = str(event.get("text", "")) if kind == "speech_start" else ""
    if isinstance(event.get("offset"), int):
        payload["offset"] = event["offset"]
    if isinstance(event.get("exhibit"), str):
        payload["exhibit"] = event["exhibit"]
    return payload


def _log_line(e: Mapping[str, Any]) -> tuple[str, str] | None:
    """A decision or tour event as one log line for Foxglove's Log panel."""
    kind = str(e.get("event", ""))
    who = f"{e.get('action_id', '')} {e.get('action', '')} ({e.get('agent', '')})".strip()
    reason = f": {e['reason']}" if e.get("reason") else ""
    if kind == "start":
        return "INFO", f"start {who} [{e.get('source', 'scenario')}]"
    if kind == "ignore":
        return "WARNING", f"ignore {who}{reason}"
    if kind == "delay":
        return "INFO", f"delay {who} waits for {e.get('waits_for', '?')}{reason}"
    if kind == "delegate":
        return "INFO", f"delegate {who} to {e.get('delegate', '?')}{reason}"
    if kind == "cancel":
        return "WARNING", f"cancel {who} by {e.get('by', '?')}"
    if kind == "fail":
        return "ERROR", f"fail {who}{reason}"
    if kind in TOUR_EVENTS:
        level = "ERROR" if kind == "nav_fail" else "INFO"
        if kind == "nav_progress":
            return None
        parts = [kind] + [
            f"{k}={e[k]}" for k in ("exhibit", "outcome", "command", "reason") if k in e
        ]
        return level, " ".join(parts)
    return None
