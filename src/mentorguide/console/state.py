"""The robot's state at a time, computed from trace events alone: one pure function.

:func:`state_at` is what the console shows, live and in replay: the sentence and its
current word, each agent's action and progress, the body (heading, gaze, emotion, each
arm's pose or animation phase), the robot's pose and route on the room map, the last
~20 s of lanes per resource, tour progress, and a log of every ignore, delay, cancel and
fail with its reason in words. ``GET /api/state`` and the replay scrubber both call it,
so what the page shows at time t is exactly what the trace says about t.

A target the controller chose at run time (``target``/``heading``/``person`` on a
``start``, SPEC §7) is used when the trace has it; older traces fall back to what the
tag names (an exhibit's position, a heading in degrees, the audience centre).
"""

from __future__ import annotations

import bisect
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from mentorguide.tour import Tour, Vec3
from mentorguide.trace import TraceEvent

__all__ = [
    "LANE_SECONDS",
    "Room",
    "TraceIndex",
    "reason_in_words",
    "state_at",
]

LANE_SECONDS = 20.0
"""How much past the lanes show, in seconds."""

_SENTENCE = re.compile(r"[^.!?…\n]+[.!?…]*[\"»”')]*")
_HOLDING = ("pose", "facial", "brows", "eyes", "look", "turn")
"""Tag types whose result stays after they complete (a pose holds; an animation and a
pointing gesture return)."""
_EMOTION_OF = {"facial": "facial", "brows": "brows", "eyes": "eyes"}


@dataclass(frozen=True, slots=True)
class Room:
    """What the map needs besides the trace: exhibits, listeners, the robot's start."""

    exhibits: tuple[dict[str, Any], ...] = ()
    listeners: tuple[Vec3, ...] = ()
    robot_start: Vec3 = (0.0, 0.0, 0.0)

    @classmethod
    def from_tour(cls, tour: Tour | None) -> Room:
        if tour is None:
            return cls()
        exhibits = tuple(
            {"id": e.id, "title": e.title or e.id, "position": list(e.position)}
            for e in tour.exhibits
        )
        return cls(exhibits=exhibits, listeners=tuple(tour.audience), robot_start=tour.robot_start)

    def exhibit_position(self, exhibit_id: str) -> Vec3 | None:
        for e in self.exhibits:
            if e["id"] == exhibit_id:
                p = e["position"]
                return (float(p[0]), float(p[1]), float(p[2]))
        return None

    def to_dict(self) -> dict[str, Any]:
        return {
            "exhibits": list(self.exhibits),
            "listeners": [list(p) for p in self.listeners],
            "robot_start": list(self.robot_start),
        }


@dataclass(slots=True)
class _Act:
    """One action's life, as far as the trace tells it."""

    action_id: str
    action: str
    agent: str
    source: str
    resources: tuple[str, ...]
    start: dict[str, Any]
    start_t: float
    duration: float | None
    parent: str | None
    end_t: float | None = None
    outcome: str | None = None
    progress: list[tuple[float, float]] = field(default_factory=list)

    @property
    def kind(self) -> str:
        return self.action.split(":", 1)[0]

    @property
    def params(self) -> list[str]:
        return self.action.split(":", 1)[1].split(";") if ":" in self.action else []

    def running_at(self, t: float) -> bool:
        return self.start_t <= t and (self.end_t is None or t < self.end_t)

    def fraction_at(self, t: float) -> float:
        """How far along at ``t``: from the duration, else the last progress report."""
        if self.end_t is not None and t >= self.end_t:
            return 1.0 if self.outcome == "complete" else self._reported(t)
        if self.duration and self.duration > 0:
            return max(0.0, min(1.0, (t - self.start_t) / self.duration))
        return self._reported(t)

    def _reported(self, t: float) -> float:
        value = 0.0
        for pt, p in self.progress:
            if pt > t:
                break
            value = p
        return value


class TraceIndex:
    """Trace events folded once into actions, words and tour steps, for fast look-ups.

    Build it again (cheap) when events are appended; :func:`state_at` does so itself
    when given a plain list.
    """

    def __init__(self, events: Sequence[TraceEvent]) -> None:
        self.header: dict[str, Any] | None = None
        # by time, stably: a live trace may write an event stamped a little earlier than
        # the one before it (a word at its planned time), and the look-ups bisect on t
        self.events = sorted((e for e in events if "t" in e), key=lambda e: float(e["t"]))
        for e in events:
            if e.get("event") == "header":
                self.header = dict(e)
                break
        self.times = [float(e["t"]) for e in self.events]
        self.acts: list[_Act] = []
        by_id: dict[str, _Act] = {}
        self.texts: list[tuple[float, str, str | None]] = []  # (t, speech text, exhibit)
        self.words: list[tuple[float, int, int]] = []
        self.speech: list[tuple[float, str]] = []  # (t, start|end)
        answer: list[Any] | None = None  # [text, where its next word is looked for]
        narrative: tuple[str, Any] = ("", None)
        for e in self.events:
            kind = e.get("event")
            t = float(e["t"])
            if kind == "speech_start":
                self.texts.append((t, str(e.get("text", "")), e.get("exhibit")))
                self.words = [w for w in self.words if w[0] < t]
                self.speech.append((t, "start"))
            elif kind in ("speech_end", "pause"):
                self.speech.append((t, "end"))  # a pause stops speech at its sentence end
            elif kind == "resume" and self.speech:
                self.speech.append((t, "start"))
                if answer is not None:  # back to the narrative's text
                    self.texts.append((t, narrative[0], narrative[1]))
                    answer = None
            elif kind == "answer":  # an answer is spoken while the narrative is paused
                if self.texts:
                    narrative = self.texts[-1][1:]
                answer = [str(e.get("text", "")), 0]
                self.texts.append((t, answer[0], e.get("exhibit")))
                self.speech.append((t, "start"))
            elif kind == "speech_mark" and e.get("mark") == "word":
                if e.get("interjection"):
                    if answer is not None:  # its words, found in order in the answer's text
                        word = str(e.get("text", ""))
                        at = answer[0].find(word, answer[1]) if word else -1
                        if at >= 0:
                            answer[1] = at + len(word)
                            self.words.append((t, at, at + len(word)))
                    continue
                off = int(e.get("offset", 0))
                self.words.append((t, off, off + int(e.get("length", 0))))
            elif kind == "start":
                act = _Act(
                    action_id=str(e.get("action_id", "")),
                    action=str(e.get("action", "")),
                    agent=str(e.get("agent", "")),
                    source=str(e.get("source", "")),
                    resources=tuple(e.get("resources", ())),
                    start=e,
                    start_t=t,
                    duration=_float(e.get("duration")),
                    parent=e.get("parent"),
                )
                self.acts.append(act)
                by_id[act.action_id] = act
            elif kind == "progress":
                found = by_id.get(str(e.get("action_id", "")))
                if found is not None:
                    found.progress.append((t, float(e.get("progress", 0.0))))
            elif kind in ("complete", "cancel", "fail"):
                found = by_id.get(str(e.get("action_id", "")))
                if found is not None and found.end_t is None:
                    found.end_t = t
                    found.outcome = str(kind)
        self.by_id = by_id
        self.requests: dict[str, TraceEvent] = {
            str(e.get("action_id")): e for e in self.events if e.get("event") == "request"
        }

    @property
    def end(self) -> float:
        return self.times[-1] if self.times else 0.0

    def upto(self, t: float) -> list[TraceEvent]:
        """The events at or before ``t``."""
        return self.events[: bisect.bisect_right(self.times, t)]


def state_at(
    events: Sequence[TraceEvent] | TraceIndex,
    t: float,
    room: Room | None = None,
    *,
    robot: str = "",
    lane_seconds: float = LANE_SECONDS,
) -> dict[str, Any]:
    """Everything the console shows at trace time ``t`` (JSON-ready, pure)."""
    index = events if isinstance(events, TraceIndex) else TraceIndex(events)
    room = room or Room()
    past = index.upto(t)
    running = [a for a in index.acts if a.running_at(t)]
    agents = {
        a.agent: {
            "action": a.action,
            "action_id": a.action_id,
            "source": a.source,
            "resources": list(a.resources),
            "progress": round(a.fraction_at(t), 4),
        }
        for a in running
    }
    resources: dict[str, dict[str, Any]] = {}
    for a in running:
        for r in a.resources:
            resources[r] = {
                "action": a.action,
                "action_id": a.action_id,
                "source": a.source,
                "progress": round(a.fraction_at(t), 4),
            }
    pose = _pose(past, room)
    body = _body(index, t, room, pose)
    return {
        "robot": robot,
        "t": round(t, 6),
        "end": round(index.end, 6),
        "header": index.header,
        "paused": _paused(past),
        "speaking": _speaking(index, t),
        "sentence": _sentence(index, t),
        "agents": agents,
        "resources": resources,
        "body": body,
        "pose": pose,
        "route": _route(past, room),
        "goal": _goal(past),
        "room": room.to_dict(),
        "lanes": _lanes(index, t, lane_seconds),
        "tour": _tour(past, room),
        "log": _log(past, index),
        "done": any(e.get("event") in ("done", "tour_done") for e in past[-3:]),
    }


# ---------------------------------------------------------------------- pieces


def _float(value: Any) -> float | None:
    try:
        return float(value) if value is not None else None
    except (TypeError, ValueError):
        return None


def _paused(past: list[TraceEvent]) -> bool:
    paused = False
    for e in past:
        kind = e.get("event")
        if kind == "pause":
            paused = True
        elif kind in ("resume", "tour_done"):
            paused = False
    return paused


def _speaking(index: TraceIndex, t: float) -> bool:
    state = False
    for st, kind in index.speech:
        if st > t:
            break
        state = kind == "start"
    return state


def _sentence(index: TraceIndex, t: float) -> dict[str, Any]:
    """The sentence holding the last word spoken by ``t``, split around that word."""
    text, exhibit = "", None
    for st, tx, ex in index.texts:
        if st > t:
            break
        text, exhibit = tx, ex
    word: tuple[int, int] | None = None
    starts = [w[0] for w in index.words]
    i = bisect.bisect_right(starts, t) - 1
    if i >= 0 and text:
        word = (index.words[i][1], index.words[i][2])
    out: dict[str, Any] = {"text": "", "before": "", "word": "", "after": "", "exhibit": exhibit}
    if not text or word is None:
        return out
    for m in _SENTENCE.finditer(text):
        if m.start() <= word[0] < m.end():
            s0, s1 = m.start(), m.end()
            out.update(
                text=_squeeze(text[s0:s1]).strip(),
                before=_squeeze(text[s0 : word[0]]).lstrip(),
                word=text[word[0] : word[1]],
                after=_squeeze(text[word[1] : s1]).rstrip(),
                offset=word[0],
            )
            break
    return out


def _squeeze(text: str) -> str:
    return re.sub(r"\s+", " ", text)


def _as_pose(value: Any) -> tuple[float, float, float] | None:
    if isinstance(value, list | tuple) and len(value) >= 2:
        heading = float(value[2]) if len(value) >= 3 else 0.0
        return (float(value[0]), float(value[1]), heading)
    return None


def _pose(past: list[TraceEvent], room: Room) -> dict[str, float]:
    """Robot base pose (x, y, heading): the last recorded pose, moved along a navigation
    in progress (straight from its start to its goal by the reported progress)."""
    x, y, heading = room.robot_start
    leg: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    for e in past:
        kind = e.get("event", "")
        pose = _as_pose(e.get("pose"))
        if kind == "nav_start":
            start = _as_pose(e.get("start")) or (x, y, heading)
            goal = _as_pose(e.get("goal"))
            leg = (start, goal) if goal is not None else None
            x, y, heading = start
        elif kind == "nav_progress" and leg is not None:
            f = max(0.0, min(1.0, float(e.get("progress", 0.0))))
            (x0, y0, _h0), (x1, y1, h1) = leg
            x, y = x0 + (x1 - x0) * f, y0 + (y1 - y0) * f
            heading = math.degrees(math.atan2(y1 - y0, x1 - x0)) if f < 1.0 else h1
        elif kind in ("nav_done", "nav_fail"):
            leg = None
            if pose is not None:
                x, y, heading = pose
        elif pose is not None:
            x, y, heading = pose
    return {"x": round(x, 4), "y": round(y, 4), "heading": round(heading, 3)}


def _route(past: list[TraceEvent], room: Room) -> list[list[float]]:
    """Where the robot has been: its start and each place a navigation began or ended."""
    points = [[room.robot_start[0], room.robot_start[1]]]
    for e in past:
        if not str(e.get("event", "")).startswith(("nav_start", "nav_done", "tour_start")):
            continue
        for key in ("start", "pose"):
            p = _as_pose(e.get(key))
            if p is not None and points[-1] != [p[0], p[1]]:
                points.append([p[0], p[1]])
    return points


def _goal(past: list[TraceEvent]) -> list[float] | None:
    """The goal of a navigation under way, if any."""
    goal: list[float] | None = None
    for e in past:
        kind = e.get("event")
        if kind == "nav_start":
            p = _as_pose(e.get("goal"))
            goal = [p[0], p[1], p[2]] if p is not None else None
        elif kind in ("nav_done", "nav_fail"):
            goal = None
    return goal


def _bearing(origin: dict[str, float], point: Sequence[float]) -> float:
    return math.degrees(math.atan2(point[1] - origin["y"], point[0] - origin["x"]))


def _target_of(act: _Act, room: Room, pose: dict[str, float]) -> list[float] | None:
    """Where a look or point aims: the recorded target, else an exhibit, else the audience."""
    target = act.start.get("target")
    if isinstance(target, list | tuple) and len(target) >= 2:
        return [float(v) for v in target]
    params = act.params
    name = params[-1] if act.kind == "point" and params else (params[0] if params else "")
    p = room.exhibit_position(name)
    if p is not None:
        return list(p)
    if room.listeners:
        n = len(room.listeners)
        person = act.start.get("person")
        if isinstance(person, int) and 0 <= person < n:
            return list(room.listeners[person])
        return [sum(q[i] for q in room.listeners) / n for i in range(3)]
    return None


def _heading_of(act: _Act, room: Room, pose: dict[str, float]) -> float | None:
    h = _float(act.start.get("heading"))
    if h is not None:
        return h
    param = act.params[0] if act.params else ""
    try:
        return float(param)
    except ValueError:
        pass
    if param == "audience" and room.listeners:
        n = len(room.listeners)
        centre = [sum(q[i] for q in room.listeners) / n for i in range(2)]
        return _bearing(pose, centre)
    p = room.exhibit_position(param)
    return _bearing(pose, p) if p is not None else None


def _wrap(a: float) -> float:
    a = math.fmod(a, 360.0)
    if a <= -180.0:
        a += 360.0
    elif a > 180.0:
        a -= 360.0
    return a


def _body(index: TraceIndex, t: float, room: Room, pose: dict[str, float]) -> dict[str, Any]:
    """The drawing's inputs: carriage heading, gaze, emotion, head and arms."""
    heading = pose["heading"]
    gaze: dict[str, Any] = {"target": None, "yaw": 0.0}
    emotion = {"facial": "neutral", "brows": "neutral", "eyes": "neutral"}
    limbs: dict[str, dict[str, Any]] = {
        r: {"pose": "neutral", "anim": None, "phase": 0.0, "point": None}
        for r in ("right_arm", "left_arm", "head")
    }
    started = [a for a in index.acts if a.start_t <= t]
    for a in started:  # in start order: later actions overwrite what earlier ones left
        running = a.running_at(t)
        frac = a.fraction_at(t)
        kind = a.kind
        if not running and kind not in _HOLDING:
            continue
        if kind == "turn":
            goal = _heading_of(a, room, pose)
            if goal is not None:
                if running:
                    heading = heading + _wrap(goal - heading) * frac
                elif a.outcome == "complete":
                    heading = goal
                else:
                    heading = heading + _wrap(goal - heading) * frac
        elif kind == "look":
            target = _target_of(a, room, pose)
            if target is not None:
                gaze = {"target": target, "person": a.start.get("person"), "yaw": 0.0}
        elif kind in _EMOTION_OF:
            value = a.params[0] if a.params else "neutral"
            emotion[_EMOTION_OF[kind]] = value
            if kind == "facial":  # an expression sets brows and eyes together
                emotion["brows"] = emotion["eyes"] = value
        elif kind == "pose":
            name = a.params[-1] if a.params else "neutral"
            for r in a.resources:
                if r in limbs:
                    limbs[r].update(pose=name, anim=None, point=None)
        elif kind == "anim":
            for r in a.resources:
                if r in limbs:
                    if running:
                        limbs[r].update(anim=a.params[1] if len(a.params) > 1 else "anim")
                        limbs[r]["phase"] = round(frac, 4)
                    elif limbs[r]["anim"] is not None:
                        limbs[r].update(anim=None, phase=0.0)
        elif kind == "point":
            target = _target_of(a, room, pose)
            for r in a.resources:
                if r in limbs:
                    limbs[r].update(point=target)
    if gaze["target"] is not None:
        gaze["yaw"] = round(_wrap(_bearing(pose, gaze["target"]) - heading), 3)
    for r, limb in limbs.items():
        if limb["point"] is not None:
            limb["point_yaw"] = round(_wrap(_bearing(pose, limb["point"]) - heading), 3)
        elif r == "head":
            limb.pop("point")
    return {
        "heading": round(_wrap(heading), 3),
        "gaze": gaze,
        "emotion": emotion,
        "head": limbs["head"],
        "right_arm": limbs["right_arm"],
        "left_arm": limbs["left_arm"],
    }


def _lanes(index: TraceIndex, t: float, seconds: float) -> dict[str, Any]:
    t0 = max(0.0, t - seconds)
    rows: dict[str, list[dict[str, Any]]] = {}
    for a in index.acts:
        if a.start_t > t or (a.end_t is not None and a.end_t < t0):
            continue
        end = a.end_t if a.end_t is not None and a.end_t <= t else None
        label = (
            a.params[1]
            if a.kind in ("pose", "anim", "point") and len(a.params) > 1
            else (a.params[0] if a.params else a.kind)
        )
        bar = {
            "action_id": a.action_id,
            "action": a.action,
            "label": f"{a.kind}:{label}",
            "source": a.source,
            "start": round(a.start_t, 6),
            "end": round(end, 6) if end is not None else None,
            "outcome": a.outcome if end is not None else None,
        }
        for r in a.resources:
            rows.setdefault(r, []).append(bar)
    words = [
        {"t": round(wt, 6), "offset": w0, "length": w1 - w0}
        for wt, w0, w1 in index.words
        if t0 <= wt <= t
    ]
    return {"from": round(t0, 6), "to": round(t, 6), "rows": rows, "words": words}


def _tour(past: list[TraceEvent], room: Room) -> dict[str, Any]:
    """Exhibits with outcomes, from the tour events (a single scenario: its exhibit)."""
    order = [e["id"] for e in room.exhibits]
    titles = {e["id"]: e["title"] for e in room.exhibits}
    outcomes: dict[str, str] = {}
    current: str | None = None
    seen: list[str] = []
    for e in past:
        kind = e.get("event")
        ex = e.get("exhibit")
        if kind == "tour_start" and isinstance(e.get("exhibits"), list):
            order = [str(x) for x in e["exhibits"]]  # the tour's own order and selection
            seen = seen or []
        if kind == "exhibit_start" and ex:
            current = str(ex)
            titles.setdefault(current, str(e.get("title") or current))
            outcomes[current] = "current"
            if current not in seen:
                seen.append(current)
        elif kind == "exhibit_done" and ex:
            outcomes[str(ex)] = str(e.get("outcome", "presented"))
            if current == ex:
                current = None
    started = any(e.get("event") == "tour_start" for e in past)
    visiting = seen + [x for x in order if x not in seen] if (seen or started) else []
    return {
        "current": current,
        "exhibits": [
            {"id": x, "title": titles.get(x, x), "outcome": outcomes.get(x)} for x in visiting
        ],
        "done": next((e.get("reason") for e in past if e.get("event") == "tour_done"), None),
    }


def _log(past: list[TraceEvent], index: TraceIndex) -> list[dict[str, Any]]:
    out = []
    for e in past:
        kind = e.get("event")
        if kind in ("ignore", "delay", "cancel", "fail", "operator", "nav_fail"):
            out.append(
                {
                    "t": e["t"],
                    "event": kind,
                    "agent": e.get("agent"),
                    "action": e.get("action"),
                    "source": e.get("source"),
                    "text": reason_in_words(e, index),
                }
            )
    return out


def _name(action_id: Any, index: TraceIndex) -> str:
    if action_id in (None, ""):
        return "?"
    act = index.by_id.get(str(action_id))
    if act is None:
        req = index.requests.get(str(action_id))
        return f"{req.get('action')} ({action_id})" if req else str(action_id)
    return f"{act.action} ({action_id})"


def reason_in_words(event: TraceEvent, index: TraceIndex | None = None) -> str:
    """One log line for a person: what happened to which action, and why."""
    index = index or TraceIndex([])
    kind = event.get("event")
    action = event.get("action") or ""
    agent = event.get("agent") or ""
    rule = event.get("rule")
    if kind == "ignore":
        reason = event.get("reason")
        if reason == "stopped":
            why = "the robot was stopping"
        elif rule == "higher_priority_holds":
            why = f"{_name(reason, index)} of higher priority holds {agent}"
        elif rule == "equal_priority_holds":
            why = f"{_name(reason, index)} of equal priority was there first"
        else:
            why = f"{reason}" if reason else "no reason recorded"
        return f"{action} ignored: {why}"
    if kind == "delay":
        return f"{action} delayed: waits for {_name(event.get('waits_for'), index)}, nearly done"
    if kind == "cancel":
        by = event.get("by")
        if by in ("stop", "preempt"):
            why = {"stop": "the scenario ended (stop)", "preempt": "preempted"}[str(by)]
        else:
            why = f"pre-empted by {_name(by, index)}"
        return f"{action} cancelled: {why}"
    if kind == "fail":
        return f"{action} failed: {event.get('reason') or 'actuator failure'}"
    if kind == "operator":
        extra = f" {event['exhibit']}" if event.get("exhibit") else ""
        src = event.get("source", "?")
        result = event.get("result")
        return f"operator {event.get('command')}{extra} from {src}" + (
            f": {result}" if result else ""
        )
    if kind == "nav_fail":
        return f"navigation to {event.get('exhibit', '?')} failed: {event.get('reason', '')}"
    return str(kind)
