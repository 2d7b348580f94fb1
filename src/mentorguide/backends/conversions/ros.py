"""ROS 1 messages as pure functions: a Command ↔ the fields of MENTOR-1's action goals.

Nothing here imports rospy: each ``to_*`` returns the goal's fields as a dict (the ROS
side builds ``Goal(**fields)``) and each ``from_*`` reads such a dict (or a message's
fields) back, so every pair is tested round trip without ROS (pyrobosim's
``ros_conversions``). The actions, shipped as ``.action`` files in
``mentorguide/backends/ros_defs/mentorguide_msgs/action/``:

=======================  =====================  =====================================
action (ROS name)        kinds                  goal
=======================  =====================  =====================================
``move_limbs_to_pose``   pose                   limbs[], poses[], speed (1 = nominal)
``play_pose_animation``  anim                   limb, animation, number_of_times
``set_face``             facial, brows, eyes    expression, brows, eyes, duration
``look_at``              look                   x, y, z, duration
``point_at``             point                  limb, x, y, z, duration
``turn_torso``           turn                   angle_deg, duration
``sol``                  (speech)               text (SSML with marks), language
``move_base``            (navigation)           ``move_base_msgs/MoveBaseAction``: target_pose
=======================  =====================  =====================================

Navigation (SPEC §10) is the standard ``move_base`` action: :func:`to_move_base_goal`
and :func:`from_move_base_goal` convert a goal (x, y, heading in degrees) to the goal's
nested fields (``target_pose.header.frame_id``, ``pose.position``, ``pose.orientation``
as a quaternion about z) and back; :func:`from_move_base_feedback` reads the base's pose.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Mapping
from typing import Any

from mentorguide.errors import BackendError
from mentorguide.protocols import Command, SpeechEvent, SpeechMark, Utterance

__all__ = [
    "ACTION_OF_KIND",
    "ACTION_TYPES",
    "MOVE_BASE",
    "from_goal",
    "from_move_base_feedback",
    "from_move_base_goal",
    "from_sol_feedback",
    "from_sol_text",
    "progress_from_feedback",
    "quaternion_to_yaw",
    "to_goal",
    "to_move_base_feedback",
    "to_move_base_goal",
    "to_sol_feedback",
    "to_sol_text",
    "yaw_to_quaternion",
]

ACTION_TYPES: Mapping[str, str] = {
    "move_limbs_to_pose": "MoveLimbsToPose",
    "play_pose_animation": "PlayPoseAnimation",
    "set_face": "SetFace",
    "look_at": "LookAt",
    "point_at": "PointAt",
    "turn_torso": "TurnTorso",
    "sol": "Speak",
}
"""ROS action name → action type in ``mentorguide_msgs``."""

ACTION_OF_KIND: Mapping[str, str] = {
    "pose": "move_limbs_to_pose",
    "anim": "play_pose_animation",
    "facial": "set_face",
    "brows": "set_face",
    "eyes": "set_face",
    "look": "look_at",
    "point": "point_at",
    "turn": "turn_torso",
}
"""Command kind → the action that performs it."""

_FACE_FIELD = {"facial": "expression", "brows": "brows", "eyes": "eyes"}


def _xyz(command: Command) -> dict[str, float]:
    if command.target is None:
        raise BackendError(
            f"ROS {command.kind} command {command.action_id!r}: needs a target (got None)"
        )
    x, y, z = command.target
    return {"x": float(x), "y": float(y), "z": float(z)}


def to_goal(command: Command, *, nominal_pose_duration: float = 1.0) -> tuple[str, dict[str, Any]]:
    """The action name and goal fields that perform ``command``."""
    kind = command.kind
    if kind not in ACTION_OF_KIND:
        raise BackendError(
            f"ROS backend: command kind must be one of {sorted(ACTION_OF_KIND)} (got {kind!r})"
        )
    action = ACTION_OF_KIND[kind]
    if kind == "pose":
        speed = nominal_pose_duration / command.duration if command.duration > 0 else 1.0
        return action, {"limbs": [command.agent], "poses": [command.name or ""], "speed": speed}
    if kind == "anim":
        return action, {
            "limb": command.agent,
            "animation": command.name or "",
            "number_of_times": int(command.times),
        }
    if kind in _FACE_FIELD:
        fields: dict[str, Any] = {"expression": "", "brows": "", "eyes": ""}
        fields[_FACE_FIELD[kind]] = command.name or ""
        fields["duration"] = command.duration
        return action, fields
    if kind == "look":
        return action, {**_xyz(command), "duration": command.duration}
    if kind == "point":
        return action, {"limb": command.agent, **_xyz(command), "duration": command.duration}
    if command.angle_deg is None:
        raise BackendError(f"ROS turn command {command.action_id!r}: needs angle_deg (got None)")
    return action, {"angle_deg": float(command.angle_deg), "duration": command.duration}


def from_goal(
    action: str,
    fields: Mapping[str, Any],
    *,
    action_id: str,
    anim_duration: float | None = None,
    nominal_pose_duration: float = 1.0,
    resources: tuple[str, ...] = (),
) -> list[Command]:
    """The command(s) a goal asks for (one per limb of ``move_limbs_to_pose``).

    ``anim_duration`` is the catalog duration of one repetition (the goal does not
    carry it); agents of ``set_face`` are ``emotion``, ``brows`` or ``eyes``.
    """
    f = fields
    if action == "move_limbs_to_pose":
        limbs, poses = list(f["limbs"]), list(f["poses"])
        if len(limbs) != len(poses):
            raise BackendError(
                f"ROS move_limbs_to_pose goal: limbs[] and poses[] must have the same length "
                f"(got {len(limbs)} and {len(poses)})"
            )
        speed = float(f["speed"]) or 1.0
        duration = nominal_pose_duration / speed
        return [
            Command(
                action_id=action_id if len(limbs) == 1 else f"{action_id}/{limb}",
                agent=str(limb),
                kind="pose",
                name=str(pose),
                duration=duration,
                resources=resources,
            )
            for limb, pose in zip(limbs, poses, strict=True)
        ]
    if action == "play_pose_animation":
        times = int(f["number_of_times"])
        return [
            Command(
                action_id=action_id,
                agent=str(f["limb"]),
                kind="anim",
                name=str(f["animation"]),
                times=times,
                duration=(anim_duration or 0.0) * times,
                resources=resources,
            )
        ]
    if action == "set_face":
        for kind, key in _FACE_FIELD.items():
            if f.get(key):
                agent = "emotion" if kind == "facial" else kind
                return [
                    Command(
                        action_id=action_id,
                        agent=agent,
                        kind=kind,
                        name=str(f[key]),
                        duration=float(f["duration"]),
                        resources=resources,
                    )
                ]
        raise BackendError("ROS set_face goal: expected one of expression, brows, eyes (all empty)")
    if action in ("look_at", "point_at"):
        target = (float(f["x"]), float(f["y"]), float(f["z"]))
        kind = "look" if action == "look_at" else "point"
        agent = "head" if action == "look_at" else str(f["limb"])
        return [
            Command(
                action_id=action_id,
                agent=agent,
                kind=kind,
                target=target,
                duration=float(f["duration"]),
                resources=resources,
            )
        ]
    if action == "turn_torso":
        return [
            Command(
                action_id=action_id,
                agent="carriage",
                kind="turn",
                angle_deg=float(f["angle_deg"]),
                duration=float(f["duration"]),
                resources=resources,
            )
        ]
    raise BackendError(
        f"ROS backend: unknown action {action!r}; expected one of {sorted(ACTION_TYPES)}"
    )


def progress_from_feedback(action: str, fields: Mapping[str, Any], duration: float) -> float:
    """Fraction done from a feedback message (animations report elapsed seconds)."""
    if action == "play_pose_animation":
        elapsed = float(fields["elapsed_time"])
        return 1.0 if duration <= 0 else min(1.0, elapsed / duration)
    return float(fields["fraction"])


# --------------------------------------------------------------------------- speech

_TOKEN = re.compile(r'<mark name="([^"]*)"/>|<break time="([0-9.]+)s"/>|<[^>]*>|[^<]+')


def to_sol_text(utterance: Utterance) -> str:
    """SSML for ``/sol``: the text XML-escaped, a ``<mark/>`` at each mark's offset,
    a ``<break/>`` at each pause (marks before breaks at the same offset)."""
    inserts: list[tuple[int, int, str]] = []
    for i, m in enumerate(utterance.marks):
        inserts.append((m.offset, 0 * 1000 + i, f'<mark name="{html.escape(m.name)}"/>'))
    for i, (offset, seconds) in enumerate(utterance.pauses):
        inserts.append((offset, 1000 + i, f'<break time="{seconds!r}s"/>'))
    inserts.sort()
    out: list[str] = []
    pos = 0
    text = utterance.text
    for offset, _order, tag in inserts:
        offset = max(0, min(offset, len(text)))
        out.append(html.escape(text[pos:offset], quote=False))
        out.append(tag)
        pos = offset
    out.append(html.escape(text[pos:], quote=False))
    lang = html.escape(utterance.language)
    return f'<speak xml:lang="{lang}">{"".join(out)}</speak>'


def from_sol_text(ssml: str, language: str | None = None) -> Utterance:
    """The utterance an SSML text describes (inverse of :func:`to_sol_text`)."""
    lang_match = re.match(r'\s*<speak(?:\s+xml:lang="([^"]*)")?\s*>', ssml)
    lang = language or (
        html.unescape(lang_match.group(1)) if lang_match and lang_match.group(1) else "en"
    )
    text: list[str] = []
    length = 0
    marks: list[SpeechMark] = []
    pauses: list[tuple[int, float]] = []
    for m in _TOKEN.finditer(ssml):
        token = m.group(0)
        if m.group(1) is not None:
            marks.append(SpeechMark(html.unescape(m.group(1)), length))
        elif m.group(2) is not None:
            pauses.append((length, float(m.group(2))))
        elif token.startswith("<"):
            continue  # <speak>, </speak>, anything else is not text
        else:
            chunk = html.unescape(token)
            text.append(chunk)
            length += len(chunk)
    return Utterance("".join(text), lang, tuple(marks), tuple(pauses))


def to_sol_feedback(event: SpeechEvent) -> dict[str, Any]:
    return {
        "event": event.kind,
        "mark": event.name or "",
        "offset": -1 if event.offset is None else event.offset,
        "length": -1 if event.length is None else event.length,
    }


def from_sol_feedback(fields: Mapping[str, Any], t: float = 0.0) -> SpeechEvent:
    kind = str(fields["event"])
    if kind not in ("start", "mark", "word", "end"):
        raise BackendError(
            f"ROS /sol feedback: event must be start, mark, word or end (got {kind!r})"
        )
    offset, length = int(fields["offset"]), int(fields["length"])
    return SpeechEvent(
        kind,  # type: ignore[arg-type]
        t,
        name=str(fields["mark"]) or None,
        offset=None if offset < 0 else offset,
        length=None if length < 0 else length,
    )


MOVE_BASE = "move_base"
"""The navigation action's name (``move_base_msgs/MoveBaseAction``)."""


def yaw_to_quaternion(heading_deg: float) -> dict[str, float]:
    """A rotation of ``heading_deg`` about z as a quaternion (x, y, z, w)."""
    half = math.radians(heading_deg) / 2.0
    return {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)}


def quaternion_to_yaw(q: Mapping[str, float]) -> float:
    """The heading (degrees, in (-180, 180]) of a quaternion's rotation about z."""
    x, y, z, w = (float(q.get(k, 0.0)) for k in ("x", "y", "z", "w"))
    yaw = math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    return 180.0 if yaw <= -180.0 else yaw


def to_move_base_goal(
    x: float, y: float, heading_deg: float, *, frame: str = "map"
) -> dict[str, Any]:
    """The fields of a ``MoveBaseGoal`` for the pose (x, y, heading) in ``frame``."""
    return {
        "target_pose": {
            "header": {"frame_id": frame},
            "pose": {
                "position": {"x": x, "y": y, "z": 0.0},
                "orientation": yaw_to_quaternion(heading_deg),
            },
        }
    }


def _pose_of(fields: Mapping[str, Any], where: str) -> tuple[float, float, float]:
    try:
        pose = fields["pose"]
        pos, q = pose["position"], pose["orientation"]
        return float(pos["x"]), float(pos["y"]), quaternion_to_yaw(q)
    except (KeyError, TypeError, ValueError) as exc:
        raise BackendError(f"{where}: expected pose.position and pose.orientation ({exc})") from exc


def from_move_base_goal(fields: Mapping[str, Any]) -> tuple[float, float, float]:
    """(x, y, heading) of a ``MoveBaseGoal``'s fields."""
    target = fields.get("target_pose")
    if not isinstance(target, Mapping):
        raise BackendError(f"move_base goal: expected target_pose (got {dict(fields)!r:.120})")
    return _pose_of(target, "move_base goal target_pose")


def from_move_base_feedback(fields: Mapping[str, Any]) -> tuple[float, float, float]:
    """The base's pose (x, y, heading) of a ``MoveBaseFeedback``'s fields."""
    base = fields.get("base_position")
    if not isinstance(base, Mapping):
        raise BackendError(
            f"move_base feedback: expected base_position (got {dict(fields)!r:.120})"
        )
    return _pose_of(base, "move_base feedback base_position")


def to_move_base_feedback(
    x: float, y: float, heading_deg: float, *, frame: str = "map"
) -> dict[str, Any]:
    """The fields of a ``MoveBaseFeedback`` for the base at (x, y, heading)."""
    goal = to_move_base_goal(x, y, heading_deg, frame=frame)
    return {"base_position": goal["target_pose"]}
