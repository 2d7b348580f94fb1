"""The lark side of the scenario parser: the tag grammar, its transformer, its errors.

Imported only for a tag that is not plain: ``type:param;…`` takes the parser's shortcut,
which needs no grammar, so a lint of plain tags never imports lark (about a seventh of
a lint's whole process).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any, Generic, TypeVar

from lark import Lark, LarkError, Token, Transformer, UnexpectedInput

from mentorguide.language.diagnostics import shorten
from mentorguide.language.transform import RawTag
from mentorguide.language.validate import Note, Outcome, Validator

__all__ = ["TagTransformer", "grammar", "read_with_grammar"]

T = TypeVar("T")


@cache
def grammar() -> Lark:
    """The tag grammar, loaded once from the package (``scenario.lark``, LALR)."""
    return Lark.open_from_package(
        "mentorguide.language",
        "scenario.lark",
        parser="lalr",
        propagate_positions=True,
    )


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


def read_with_grammar(validator: Validator, body: str, text: str) -> Outcome:
    """``text`` (the tag ``body`` as cleaned) read by the grammar and validated; a text
    the grammar cannot read gets its syntax note."""
    try:
        tree = grammar().parse(f"<{text}>")
        transformer: TagTransformer[Outcome] = TagTransformer(validator.validate)
        return transformer.transform(tree)
    except UnexpectedInput as exc:
        return Outcome(None, (), Note("syntax", _syntax_message(body, exc)))
    except LarkError as exc:  # pragma: no cover - any other lark complaint
        return Outcome(None, (), Note("syntax", f"cannot read {shorten(body)}: {exc}"))


def _syntax_message(body: str, exc: UnexpectedInput) -> str:
    shown = shorten(f"<{body}>")
    if ":" not in body:
        return f"cannot read {shown} as a tag: no ':' after the type (expected <TYPE:PARAM;...>)"
    if body.lstrip().startswith(":"):
        return f"cannot read {shown} as a tag: the type is missing before ':'"
    return f"cannot read {shown} as a tag <TYPE:PARAM;...> (at column {exc.column} of the tag)"
