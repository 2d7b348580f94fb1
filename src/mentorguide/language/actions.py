"""Typed actions: one frozen model per tag type, in a union discriminated by ``type``.

``render()`` gives the canonical tag text, so ``render(parse(x)) == x`` for canonical
input. Agent names for pose/anim are part of the tag; the other types act on the agent
that the robot profile assigns to the tag type (MENTOR-1: facial → emotion, look → head,
turn → carriage, exh → android).

``Point`` is not a tag: the android agent creates it as part of ``<exh:ID>``.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, field_validator

PAUSE_MAX_S = 30.0
"""The longest pause (SPEC §2: 0 < s <= 30)."""
COORD_MAX_M = 100.0
"""The largest |x|, |y|, |z| of a look point, in metres (SPEC §2)."""
ANGLE_MAX_DEG = 360.0
"""Turn angles are -360..360 degrees (SPEC §2)."""
TIMES_MAX = 10
"""Repetitions of an animation are 1..10 (SPEC §2)."""

__all__ = [
    "ANGLE_MAX_DEG",
    "COORD_MAX_M",
    "PAUSE_MAX_S",
    "TAG_TYPES",
    "TIMES_MAX",
    "Action",
    "Anim",
    "Brows",
    "Exh",
    "Eyes",
    "Facial",
    "Look",
    "Pause",
    "Point",
    "Pose",
    "Turn",
    "action_adapter",
    "format_number",
]


def format_number(value: float) -> str:
    """Shortest faithful text for a number in a tag: ``1``, ``0.8``, ``-2.5``."""
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


class _Tag(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

    def params(self) -> tuple[str, ...]:
        """The tag's positional parameters as canonical text."""
        raise NotImplementedError

    def render(self) -> str:
        """Canonical tag text, e.g. ``<anim:right_arm;wave;1>``."""
        type_: str = getattr(self, "type")  # noqa: B009 - each subclass defines it
        return f"<{type_}:{';'.join(self.params())}>"

    def __str__(self) -> str:
        return self.render()


class Pose(_Tag):
    """Move an agent's joints to a named pose, then hold it."""

    type: Literal["pose"] = "pose"
    agent: str
    name: str

    def params(self) -> tuple[str, ...]:
        return (self.agent, self.name)


class Anim(_Tag):
    """Play a named animation ``times`` times (1..10)."""

    type: Literal["anim"] = "anim"
    agent: str
    name: str
    times: int = Field(default=1, ge=1, le=TIMES_MAX)

    def params(self) -> tuple[str, ...]:
        return (self.agent, self.name, str(self.times))


class Facial(_Tag):
    """Show an emotion on the face (brows and eyes together)."""

    type: Literal["facial"] = "facial"
    emotion: str

    def params(self) -> tuple[str, ...]:
        return (self.emotion,)


class Brows(_Tag):
    """Set the brows to a named position."""

    type: Literal["brows"] = "brows"
    position: str

    def params(self) -> tuple[str, ...]:
        return (self.position,)


class Eyes(_Tag):
    """Tint the display eyes."""

    type: Literal["eyes"] = "eyes"
    tint: str

    def params(self) -> tuple[str, ...]:
        return (self.tint,)


class Look(_Tag):
    """Gaze at ``audience``, ``listener`` (a random one), an exhibit id, or ``x,y,z``."""

    type: Literal["look"] = "look"
    target: str

    def params(self) -> tuple[str, ...]:
        return (self.target,)

    @property
    def point(self) -> tuple[float, float, float] | None:
        """The target as coordinates when it is written as ``x,y,z``."""
        return _parse_xyz(self.target)

    @field_validator("target")
    @classmethod
    def _bounded(cls, target: str) -> str:
        xyz = _parse_xyz(target)
        if xyz is not None and not all(math.isfinite(v) and abs(v) <= COORD_MAX_M for v in xyz):
            raise ValueError(f"a look point is finite and within {COORD_MAX_M:g} m (got {target})")
        return target


class Turn(_Tag):
    """Rotate the torso to ``audience``, an exhibit id, or an angle in degrees."""

    type: Literal["turn"] = "turn"
    target: str

    def params(self) -> tuple[str, ...]:
        return (self.target,)

    @property
    def angle(self) -> float | None:
        """The target as degrees when it is written as a number."""
        try:
            return float(self.target)
        except ValueError:
            return None

    @field_validator("target")
    @classmethod
    def _bounded(cls, target: str) -> str:
        try:
            angle = float(target)
        except ValueError:
            return target
        if not (math.isfinite(angle) and abs(angle) <= ANGLE_MAX_DEG):
            raise ValueError(f"a turn angle is -360..360 degrees (got {target})")
        return target


class Exh(_Tag):
    """Interact with an exhibit: turn to it, look at it and point at it (composite)."""

    type: Literal["exh"] = "exh"
    exhibit: str

    def params(self) -> tuple[str, ...]:
        return (self.exhibit,)


class Pause(_Tag):
    """Silence in speech for ``seconds``."""

    type: Literal["pause"] = "pause"
    seconds: float = Field(gt=0.0, le=PAUSE_MAX_S, allow_inf_nan=False)

    def params(self) -> tuple[str, ...]:
        return (format_number(self.seconds),)


class Point(_Tag):
    """Point an arm at a target (a part of ``<exh:ID>``; not written in scenarios)."""

    type: Literal["point"] = "point"
    agent: str
    target: str

    def params(self) -> tuple[str, ...]:
        return (self.agent, self.target)


Action = Annotated[
    Pose | Anim | Facial | Brows | Eyes | Look | Turn | Exh | Pause | Point,
    Field(discriminator="type"),
]
"""Any action; pydantic picks the model by ``type``."""

action_adapter: TypeAdapter[Action] = TypeAdapter(Action, config=ConfigDict(defer_build=True))
"""Validate/serialise an :data:`Action` from/to dicts and JSON (its validator is built on
first use: a lint never uses it)."""

TAG_TYPES: tuple[str, ...] = (
    "pose",
    "anim",
    "facial",
    "brows",
    "eyes",
    "look",
    "turn",
    "exh",
    "pause",
)
"""Tag types a scenario may contain, in the SPEC's order."""


def _parse_xyz(text: str) -> tuple[float, float, float] | None:
    parts = text.split(",")
    if len(parts) != 3:
        return None
    try:
        x, y, z = (float(p) for p in parts)
    except ValueError:
        return None
    return (x, y, z)
