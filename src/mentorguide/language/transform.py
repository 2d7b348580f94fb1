"""From lark's parse tree of one tag to a typed action: one method per grammar rule.

The grammar (``scenario.lark``) yields ``tag(type, params(param...))``. The transformer
turns the leaves into a :class:`RawTag` (type and positional params as written, with their
columns) and, in :meth:`TagTransformer.tag`, hands it to a *builder* — the validator of
:mod:`mentorguide.language.validate`, which repairs names and builds the frozen pydantic
action model. Building never raises: a pydantic error becomes a diagnostic (see
:func:`build_model`), so no ``VisitError`` can escape the parser.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from lark import Token, Transformer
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

__all__ = ["MODELS", "RawTag", "TagTransformer", "build_model"]

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class RawTag:
    """A tag as written: its type and its positional params (trimmed), before validation."""

    type: str
    params: tuple[str, ...]


class TagTransformer(Transformer[Token, T], Generic[T]):
    """Tree of ``scenario.lark`` → whatever ``build`` makes of the :class:`RawTag`."""

    def __init__(self, build: Callable[[RawTag], T]) -> None:
        super().__init__()
        self._build = build

    def start(self, children: list[T]) -> T:
        return children[0]

    def tag(self, children: list[Any]) -> T:
        type_tok: Token = children[0]
        params: list[str] = children[1] if len(children) > 1 else []
        return self._build(RawTag(type=str(type_tok), params=tuple(params)))

    def type(self, children: list[Token]) -> Token:
        return children[0]

    def params(self, children: list[str]) -> list[str]:
        return children

    def param(self, children: list[Token]) -> str:
        return str(children[0]) if children else ""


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
