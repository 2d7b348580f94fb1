"""Zenoh messages as pure functions: key expressions and JSON payloads, both ways.

Nothing here imports zenoh: each ``to_*`` turns a mentorguide value into the bytes put
on the wire and each ``from_*`` turns them back, so the pairs are tested round trip
without a network (pyrobosim's ``ros_conversions`` model). The wire format is UTF-8
JSON, one object per message, with a ``"v"`` version field.

Key expressions, per robot id (``mentorguide/<robot>/…``):

================  ==========  =================================================
key               primitive   payload
================  ==========  =================================================
``act/<agent>``   queryable   a :class:`~mentorguide.protocols.Command`; replies
                              are :class:`ActStatus` (accepted, progress…, then
                              one of complete / cancelled / failed)
``cancel``        put/sub     ``{"action_id", "controller"}``: stop that command now
``state``         queryable   the simulated body and its command log (JSON)
``alive``         liveliness  present while the robot process runs
``controller/<id>`` liveliness  present while a controller runs; when it goes,
                              the robot cancels that controller's commands and
                              its claim ends
``claim``         queryable   ``{"controller", "name"}``: one :class:`Claim` reply;
                              the first live controller to claim owns the robot,
                              any other is refused naming the owner (SPEC §12)
``speech/say``    queryable   ``{"id", "utterance"}``; replies are speech events
``speech/plan``   queryable   an utterance; one reply: the timed plan
``speech/cancel`` put/sub     ``{"id": …}``: stop speaking now
``trace``         put/sub     one trace event (the controller publishes it live)
``people``        put/sub     the tracked people: a JSON list of
                              ``{"id", "head": [x, y, z], "engaged"}`` (any
                              perception stack can feed it; SPEC §11)
================  ==========  =================================================
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

from mentorguide.errors import BackendError
from mentorguide.player.speech.plan import SpeechPlan
from mentorguide.protocols import Command, Person, SpeechEvent, SpeechMark, Utterance

__all__ = [
    "NAVIGATE_AGENT",
    "WIRE_VERSION",
    "ActStatus",
    "Claim",
    "ZenohKeys",
    "command_controller",
    "from_act_status",
    "from_cancel",
    "from_claim",
    "from_claim_reply",
    "from_command",
    "from_people",
    "from_speech_event",
    "from_speech_plan",
    "from_speech_request",
    "from_trace_event",
    "from_utterance",
    "message_controller",
    "navigate_command",
    "navigate_goal",
    "robot_id",
    "to_act_status",
    "to_cancel",
    "to_claim",
    "to_claim_reply",
    "to_command",
    "to_people",
    "to_speech_event",
    "to_speech_plan",
    "to_speech_request",
    "to_trace_event",
    "to_utterance",
]

WIRE_VERSION = 1

StatusKind = Literal["accepted", "progress", "complete", "cancelled", "failed"]
_STATUS_KINDS: frozenset[str] = frozenset(
    {"accepted", "progress", "complete", "cancelled", "failed"}
)


def robot_id(name: str) -> str:
    """A key-expression-safe robot id from a profile name (``MENTOR-1`` → ``mentor_1``)."""
    slug = re.sub(r"[^a-z0-9_]+", "_", name.lower()).strip("_")
    return slug or "robot"


@dataclass(frozen=True, slots=True)
class ZenohKeys:
    """The key expressions of one robot (see the module docstring)."""

    robot: str
    prefix: str = "mentorguide"

    @property
    def root(self) -> str:
        return f"{self.prefix}/{self.robot}"

    def act(self, agent: str) -> str:
        return f"{self.root}/act/{agent}"

    @property
    def act_all(self) -> str:
        return f"{self.root}/act/*"

    @property
    def cancel(self) -> str:
        return f"{self.root}/cancel"

    @property
    def claim(self) -> str:
        return f"{self.root}/claim"

    @property
    def state(self) -> str:
        return f"{self.root}/state"

    @property
    def alive(self) -> str:
        return f"{self.root}/alive"

    def controller(self, controller_id: str) -> str:
        return f"{self.root}/controller/{controller_id}"

    @property
    def controller_all(self) -> str:
        return f"{self.root}/controller/*"

    @property
    def speech_say(self) -> str:
        return f"{self.root}/speech/say"

    @property
    def speech_plan(self) -> str:
        return f"{self.root}/speech/plan"

    @property
    def speech_cancel(self) -> str:
        return f"{self.root}/speech/cancel"

    @property
    def trace(self) -> str:
        return f"{self.root}/trace"

    @property
    def people(self) -> str:
        return f"{self.root}/people"


@dataclass(frozen=True, slots=True)
class ActStatus:
    """One reply to an action query: where the command stands on the robot."""

    action_id: str
    kind: StatusKind
    fraction: float = 0.0
    error: str | None = None

    @property
    def terminal(self) -> bool:
        return self.kind in ("complete", "cancelled", "failed")


# --------------------------------------------------------------------------- helpers


def _dump(obj: dict[str, Any]) -> bytes:
    return json.dumps({"v": WIRE_VERSION, **obj}, separators=(",", ":")).encode()


def _load(data: bytes | str, what: str) -> dict[str, Any]:
    try:
        obj = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise BackendError(f"zenoh {what} message: expected JSON, got {data!r:.80}") from exc
    if not isinstance(obj, dict):
        raise BackendError(f"zenoh {what} message: expected a JSON object, got {obj!r:.80}")
    if obj.get("v", WIRE_VERSION) != WIRE_VERSION:
        raise BackendError(
            f"zenoh {what} message: wire version {obj.get('v')!r}, this mentorguide speaks "
            f"{WIRE_VERSION}; run the same mentorguide version on both sides"
        )
    return cast(dict[str, Any], obj)


def _vec3(value: Any) -> tuple[float, float, float] | None:
    if value is None:
        return None
    x, y, z = value
    return (float(x), float(y), float(z))


# --------------------------------------------------------------------------- commands


NAVIGATE_AGENT = "base"
"""The pseudo-agent of a navigation command (outside the forest, SPEC §10)."""


def navigate_command(
    action_id: str,
    x: float,
    y: float,
    heading_deg: float,
    *,
    speed: float | None = None,
    turn_rate: float | None = None,
    duration: float = 0.0,
) -> Command:
    """A navigation goal as a Zenoh command: kind ``navigate`` on agent ``base``,
    ``target`` = (x, y, heading_deg), the tour's speeds in ``name``
    (``speed=0.4;turn_rate=45``), ``duration`` the expected seconds (for deadlines)."""
    speeds = []
    if speed is not None:
        speeds.append(f"speed={speed:g}")
    if turn_rate is not None:
        speeds.append(f"turn_rate={turn_rate:g}")
    return Command(
        action_id,
        NAVIGATE_AGENT,
        "navigate",
        ";".join(speeds) or None,
        target=(x, y, heading_deg),
        duration=duration,
    )


def navigate_goal(command: Command) -> tuple[float, float, float, float | None, float | None]:
    """(x, y, heading, speed, turn_rate) of a :func:`navigate_command`."""
    if command.target is None:
        raise BackendError(f"navigate command {command.action_id!r}: needs target (x, y, heading)")
    speeds: dict[str, float] = {}
    for part in (command.name or "").split(";"):
        key, _, value = part.partition("=")
        try:
            if key.strip():
                speeds[key.strip()] = float(value)
        except ValueError:
            raise BackendError(
                f"navigate command {command.action_id!r}: speeds must be numbers (got {command.name!r})"
            ) from None
    x, y, heading = command.target
    return x, y, heading, speeds.get("speed"), speeds.get("turn_rate")


def to_command(command: Command, controller: str | None = None) -> bytes:
    """The command's JSON; ``controller`` names the sender (see :func:`command_controller`)."""
    return _dump(
        {
            "controller": controller,
            "action_id": command.action_id,
            "agent": command.agent,
            "kind": command.kind,
            "name": command.name,
            "times": command.times,
            "target": list(command.target) if command.target is not None else None,
            "angle_deg": command.angle_deg,
            "duration": command.duration,
            "resources": list(command.resources),
        }
    )


def from_command(data: bytes | str) -> Command:
    obj = _load(data, "command")
    try:
        return Command(
            action_id=str(obj["action_id"]),
            agent=str(obj["agent"]),
            kind=str(obj["kind"]),
            name=None if obj.get("name") is None else str(obj["name"]),
            times=int(obj.get("times", 1)),
            target=_vec3(obj.get("target")),
            angle_deg=None if obj.get("angle_deg") is None else float(obj["angle_deg"]),
            duration=float(obj.get("duration", 0.0)),
            resources=tuple(str(r) for r in obj.get("resources", ())),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise BackendError(
            f"zenoh command message: expected action_id, agent, kind and numeric fields "
            f"({exc}), got {obj!r:.120}"
        ) from exc


def to_act_status(status: ActStatus) -> bytes:
    return _dump(
        {
            "action_id": status.action_id,
            "status": status.kind,
            "fraction": status.fraction,
            "error": status.error,
        }
    )


def from_act_status(data: bytes | str) -> ActStatus:
    obj = _load(data, "action status")
    kind = obj.get("status")
    if kind not in _STATUS_KINDS:
        raise BackendError(
            f"zenoh action status message: status must be one of {sorted(_STATUS_KINDS)}, "
            f"got {kind!r}"
        )
    return ActStatus(
        action_id=str(obj.get("action_id", "")),
        kind=cast(StatusKind, kind),
        fraction=float(obj.get("fraction", 0.0)),
        error=None if obj.get("error") is None else str(obj["error"]),
    )


def to_cancel(action_id: str, controller: str | None = None) -> bytes:
    """A cancel; ``controller`` names the sender (the robot ignores other owners')."""
    return _dump({"action_id": action_id, "controller": controller})


def from_cancel(data: bytes | str) -> str:
    obj = _load(data, "cancel")
    if "action_id" not in obj:
        raise BackendError(f"zenoh cancel message: expected an action_id, got {obj!r:.80}")
    return str(obj["action_id"])


def command_controller(data: bytes | str) -> str | None:
    """The controller id a command message names, if any."""
    return message_controller(data, "command")


def message_controller(data: bytes | str, what: str = "controller") -> str | None:
    """The ``controller`` id any message (command, cancel, speech request) names, if any."""
    value = _load(data, what).get("controller")
    return None if value is None else str(value)


# --------------------------------------------------------------------------- ownership


@dataclass(frozen=True, slots=True)
class Claim:
    """The robot's answer to a claim: who owns it now, and whether that is the asker.

    ``owner`` is the owning controller's id (its zenoh session id), ``owner_name`` what
    it said it is (command, pid, host), for the refusal message.
    """

    granted: bool
    owner: str
    owner_name: str = ""


def to_claim(controller: str, name: str = "") -> bytes:
    return _dump({"controller": controller, "name": name})


def from_claim(data: bytes | str) -> tuple[str, str]:
    """(controller id, name) of a claim message."""
    obj = _load(data, "claim")
    if not isinstance(obj.get("controller"), str) or not obj["controller"]:
        raise BackendError(f"zenoh claim message: expected a controller id, got {obj!r:.80}")
    return obj["controller"], str(obj.get("name", ""))


def to_claim_reply(claim: Claim) -> bytes:
    return _dump({"granted": claim.granted, "owner": claim.owner, "owner_name": claim.owner_name})


def from_claim_reply(data: bytes | str) -> Claim:
    obj = _load(data, "claim reply")
    if not isinstance(obj.get("granted"), bool) or not isinstance(obj.get("owner"), str):
        raise BackendError(
            f"zenoh claim reply: expected granted (bool) and owner (str), got {obj!r:.80}"
        )
    return Claim(obj["granted"], obj["owner"], str(obj.get("owner_name", "")))


# --------------------------------------------------------------------------- speech


def _utterance_obj(utterance: Utterance) -> dict[str, Any]:
    return {
        "text": utterance.text,
        "language": utterance.language,
        "marks": [[m.name, m.offset] for m in utterance.marks],
        "pauses": [[o, s] for o, s in utterance.pauses],
    }


def _utterance_from(obj: dict[str, Any]) -> Utterance:
    return Utterance(
        text=str(obj["text"]),
        language=str(obj.get("language", "en")),
        marks=tuple(SpeechMark(str(n), int(o)) for n, o in obj.get("marks", ())),
        pauses=tuple((int(o), float(s)) for o, s in obj.get("pauses", ())),
    )


def to_utterance(utterance: Utterance) -> bytes:
    return _dump(_utterance_obj(utterance))


def from_utterance(data: bytes | str) -> Utterance:
    obj = _load(data, "utterance")
    try:
        return _utterance_from(obj)
    except (KeyError, TypeError, ValueError) as exc:
        raise BackendError(
            f"zenoh utterance message: expected text, marks, pauses ({exc})"
        ) from exc


def to_speech_request(
    request_id: str, utterance: Utterance, controller: str | None = None
) -> bytes:
    return _dump(
        {"id": request_id, "utterance": _utterance_obj(utterance), "controller": controller}
    )


def from_speech_request(data: bytes | str) -> tuple[str, Utterance]:
    obj = _load(data, "speech request")
    try:
        return str(obj["id"]), _utterance_from(obj["utterance"])
    except (KeyError, TypeError, ValueError) as exc:
        raise BackendError(f"zenoh speech request: expected id and utterance ({exc})") from exc


def to_speech_event(event: SpeechEvent) -> bytes:
    return _dump(_event_obj(event))


def from_speech_event(data: bytes | str) -> SpeechEvent:
    return _event_from(_load(data, "speech event"))


def _event_obj(event: SpeechEvent) -> dict[str, Any]:
    return {
        "kind": event.kind,
        "t": event.t,
        "name": event.name,
        "offset": event.offset,
        "length": event.length,
    }


def _event_from(obj: dict[str, Any]) -> SpeechEvent:
    kind = obj.get("kind")
    if kind not in ("start", "mark", "word", "end"):
        raise BackendError(
            f"zenoh speech event: kind must be start, mark, word or end, got {kind!r}"
        )
    return SpeechEvent(
        kind=kind,
        t=float(obj.get("t", 0.0)),
        name=None if obj.get("name") is None else str(obj["name"]),
        offset=None if obj.get("offset") is None else int(obj["offset"]),
        length=None if obj.get("length") is None else int(obj["length"]),
    )


def to_speech_plan(plan: SpeechPlan) -> bytes:
    return _dump(
        {
            "utterance": _utterance_obj(plan.utterance),
            "duration": plan.duration,
            "events": [_event_obj(e) for e in plan.events],
        }
    )


def from_speech_plan(data: bytes | str) -> SpeechPlan:
    obj = _load(data, "speech plan")
    try:
        return SpeechPlan(
            _utterance_from(obj["utterance"]),
            float(obj["duration"]),
            tuple(_event_from(e) for e in obj["events"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise BackendError(
            f"zenoh speech plan: expected utterance, duration, events ({exc})"
        ) from exc


# --------------------------------------------------------------------------- trace


def to_trace_event(event: dict[str, Any]) -> bytes:
    return json.dumps(event, separators=(",", ":"), default=str).encode()


def from_trace_event(data: bytes | str) -> dict[str, Any]:
    try:
        obj = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise BackendError(f"zenoh trace message: expected JSON, got {data!r:.80}") from exc
    if not isinstance(obj, dict) or "event" not in obj:
        raise BackendError(f"zenoh trace message: expected a trace event object, got {obj!r:.80}")
    return cast(dict[str, Any], obj)


# --------------------------------------------------------------------------- people


def to_people(people: Sequence[Person]) -> bytes:
    """The tracked people as the ``people`` key's JSON list."""
    return json.dumps(
        [{"id": p.id, "head": list(p.head), "engaged": p.engaged} for p in people],
        separators=(",", ":"),
    ).encode()


def from_people(data: bytes | str) -> list[Person]:
    """Parse a ``people`` message: a JSON list of ``{"id", "head": [x, y, z], "engaged"}``
    (``engaged`` optional, default true); a bad message raises :class:`BackendError`
    naming what is wrong, so a broken publisher cannot move the robot's gaze."""
    try:
        obj = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise BackendError(f"zenoh people message: expected JSON, got {data!r:.80}") from exc
    if not isinstance(obj, list):
        raise BackendError(
            f"zenoh people message: expected a JSON list of persons, got {obj!r:.80}"
        )
    out: list[Person] = []
    for i, item in enumerate(obj, start=1):
        where = f"zenoh people message, person {i}"
        if not isinstance(item, dict):
            raise BackendError(f"{where}: expected an object, got {item!r:.80}")
        pid, head, engaged = item.get("id"), item.get("head"), item.get("engaged", True)
        if not isinstance(pid, str | int) or isinstance(pid, bool) or str(pid) == "":
            raise BackendError(f"{where}: 'id' must be a non-empty string (got {pid!r:.40})")
        if (
            not isinstance(head, list)
            or len(head) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in head)
            or not all(math.isfinite(v) and abs(v) <= 100.0 for v in head)
        ):
            raise BackendError(
                f"{where}: 'head' must be [x, y, z], finite metres within 100 m (got {head!r:.80})"
            )
        if not isinstance(engaged, bool):
            raise BackendError(f"{where}: 'engaged' must be true or false (got {engaged!r:.40})")
        x, y, z = (float(v) for v in head)
        out.append(Person(str(pid), (x, y, z), engaged))
    return out
