"""SSML for speech engines: the spoken text, XML-escaped, with a mark at each tag.

espeak-ng reports a ``<mark name="…"/>`` when speech reaches it, and a mark inside a
word splits the word (SPEC §9), so a mark is placed at the white space before the word
its tag fires at: a tag written inside a word moves back to the start of that word.
Pauses become ``<break time="…ms"/>`` at the same kind of position.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mentorguide.protocols import Utterance


def escape(text: str) -> str:
    """``&``, ``<`` and ``>`` escaped, as ``xml.sax.saxutils.escape`` and ``html.escape``
    do — without importing either: the first pulls in ``urllib.request`` and ``ssl``, the
    second ``html.entities`` (25 ms and 1 % of every lint)."""
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def quoteattr(value: str) -> str:
    """An XML attribute value in double quotes, escaped."""
    escaped = escape(value).replace('"', "&quot;")
    return '"' + escaped.replace("\n", "&#10;").replace("\r", "&#13;").replace("\t", "&#9;") + '"'


__all__ = [
    "break_element",
    "mark_element",
    "mark_position",
    "render_ssml",
    "utterance_to_ssml",
]


def mark_position(text: str, offset: int) -> int:
    """Where a mark for a tag at ``offset`` goes in ``text``: never inside a word."""
    p = max(0, min(offset, len(text)))
    if 0 < p < len(text) and not text[p - 1].isspace() and not text[p].isspace():
        while p > 0 and not text[p - 1].isspace():
            p -= 1
    return p


def break_element(seconds: float) -> str:
    """``<break time="800ms"/>`` for a pause of ``seconds``."""
    return f'<break time="{max(0, round(seconds * 1000))}ms"/>'


def mark_element(name: str) -> str:
    """``<mark name="t0"/>``."""
    return f"<mark name={quoteattr(name)}/>"


def render_ssml(text: str, language: str, items: list[tuple[int, str]]) -> str:
    """``<speak>`` document: ``text`` escaped, each (offset, element) at its mark position.

    Items at the same position keep their given order.
    """
    placed = sorted(
        (
            (mark_position(text, offset), order, element)
            for order, (offset, element) in enumerate(items)
        ),
    )
    out: list[str] = [f"<speak xml:lang={quoteattr(language)}>"]
    prev = 0
    for pos, _, element in placed:
        out.append(escape(text[prev:pos]))
        out.append(element)
        prev = pos
    out.append(escape(text[prev:]))
    out.append("</speak>")
    return "".join(out)


def utterance_to_ssml(utterance: Utterance) -> str:
    """``<speak>`` document for an utterance: escaped text, marks and breaks in place."""
    items = [(m.offset, mark_element(m.name)) for m in utterance.marks]
    items += [(offset, break_element(seconds)) for offset, seconds in utterance.pauses]
    items.sort(key=lambda item: item[0])
    return render_ssml(utterance.text, utterance.language, items)
