"""From one tag as written to a typed action: the :class:`RawTag` and the models.

The grammar (``scenario.lark``) yields ``tag(type, params(param...))``; its transformer
(:class:`~mentorguide.language.grammar_reader.TagTransformer`, where lark is imported)
turns the leaves into a :class:`RawTag` (type and positional params as written), as the
parser's shortcut for plain tags does without lark, and hands it to a *builder* — the
validator of :mod:`mentorguide.language.validate`, which repairs names and builds the
frozen pydantic action model. Building never raises: a pydantic error becomes a
diagnostic (see :func:`build_model`), so no ``VisitError`` can escape the parser.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from mentorguide.language.actions import (
    Action,
    Anim,
    Brows,
    Exh,
    Eyes,
    Facial,
    Look,
    Pause,
    Pose,
    Turn,
)

__all__ = ["MODELS", "RawTag", "build_model"]


@dataclass(frozen=True, slots=True)
class RawTag:
    """A tag as written: its type and its positional params (trimmed), before validation."""

    type: str
    params: tuple[str, ...]


MODELS: dict[str, type[Any]] = {
    "pose": Pose,
    "anim": Anim,
    "facial": Facial,
    "brows": Brows,
    "eyes": Eyes,
    "look": Look,
    "turn": Turn,
    "exh": Exh,
    "pause": Pause,
}
"""The action model of each tag type."""


def build_model(type_: str, fields: dict[str, Any]) -> Action | str:
    """Build the frozen action model, or return pydantic's complaint as a sentence."""
    try:
        action: Action = MODELS[type_](**fields)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        return f"{where}: {first['msg']}"
    return action
