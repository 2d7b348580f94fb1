"""Measuring and cutting narrative text: length tolerance, whitespace, sentences.

Length is counted as the paper does: characters of the spoken text, spaces included,
with each run of white space collapsed to one space and the ends stripped (the corpus's
``narrative_chars`` uses the same rule). The tolerance is ±min(100, 15 %) of the target.
"""

from __future__ import annotations

import re

__all__ = [
    "length_bounds",
    "measure",
    "normalise",
    "sanitise_narrative",
    "split_sentences",
    "tolerance",
    "within_tolerance",
]

_WS = re.compile(r"\s+")
_TAGLIKE = re.compile(r"<[^<>\n]{0,200}>")
_SENTENCE_END = re.compile(r"[.!?…]+[\"»”')\]]*(?=\s+[\"«“(\[]?[A-ZА-ЯЁ0-9])")


def normalise(text: str) -> str:
    """Collapse white space runs to one space and strip the ends."""
    return _WS.sub(" ", text).strip()


def measure(text: str) -> int:
    """The length of a narrative in characters (after :func:`normalise`)."""
    return len(normalise(text))


def tolerance(length: int) -> int:
    """±min(100, 15 %) of the target length, in whole characters."""
    return int(min(100.0, 0.15 * length))


def length_bounds(length: int) -> tuple[int, int]:
    """The accepted range ``(low, high)`` for a target length, both inclusive."""
    tol = tolerance(length)
    return max(1, length - tol), length + tol


def within_tolerance(text: str, length: int) -> bool:
    low, high = length_bounds(length)
    return low <= measure(text) <= high


def sanitise_narrative(text: str) -> str:
    """A narrative as plain speech: no tag-like spans, no stray angle brackets, no markdown.

    The narrative stage's output (LLM or extract) goes through this, so text injected into
    a description (``<anim:right_arm;wave;50>``) can never reach the tagging stage as a tag.
    """
    out = _TAGLIKE.sub(" ", text)
    out = out.replace("<", " ").replace(">", " ")
    out = re.sub(r"(\*\*|__|`+|^#+\s*)", "", out, flags=re.MULTILINE)
    out = normalise(out)
    if len(out) >= 2 and out[0] == out[-1] and out[0] in "\"'":
        out = out[1:-1].strip()
    return out


def split_sentences(text: str) -> list[str]:
    """Sentences of a text, in order, each normalised (paragraph breaks end a sentence)."""
    sentences: list[str] = []
    for paragraph in re.split(r"\n\s*\n", text):
        flat = normalise(paragraph)
        if not flat:
            continue
        start = 0
        for match in _SENTENCE_END.finditer(flat):
            sentences.append(flat[start : match.end()].strip())
            start = match.end()
        if flat[start:].strip():
            sentences.append(flat[start:].strip())
    return sentences
