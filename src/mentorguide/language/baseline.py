"""The baseline annotation format (SPEC §6, §8): one emotion tag and one other tag per sentence.

The paper's baseline system annotates each sentence with **exactly one emotion tag**
(an action of the emotion tree: ``facial``, ``brows``, ``eyes``) and **exactly one other
action tag** (anything else but ``pause``; the default behaviours — ``turn:audience``,
``look:listener``, a neutral pose — are ordinary tags there). :func:`check_baseline`
reports every sentence that breaks the rule, as error diagnostics at the sentence
(``baseline-emotion``, ``baseline-action``); :func:`sentence_spans` is how sentences are
cut: a run of ``.``, ``!``, ``?`` or ``…`` before white space ends one (``0.3`` does not). A tag belongs to the sentence of the
word it fires on (tags between two sentences open the next).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from mentorguide.language.diagnostics import Diagnostic
from mentorguide.language.parser import Scenario, Tag
from mentorguide.profile import Profile

__all__ = [
    "BaselineSentence",
    "baseline_sentences",
    "check_baseline",
    "emotion_tag_types",
    "sentence_spans",
]

_END = re.compile(r"[.!?…]+[\"»”')\]]*(?=\s|$)")
_WORD = re.compile(r"\w", re.UNICODE)


def sentence_spans(text: str) -> list[tuple[int, int]]:
    """``[start, end)`` of every sentence of ``text`` that has a word in it."""
    spans: list[tuple[int, int]] = []
    start = 0
    for m in _END.finditer(text):
        spans.append((start, m.end()))
        start = m.end()
    spans.append((start, len(text)))
    out = []
    for a, b in spans:
        first = _WORD.search(text, a, b)
        if first is not None:
            out.append((first.start(), b))
    return out


def emotion_tag_types(profile: Profile) -> frozenset[str]:
    """Tag types that act on the emotion tree (the tree of the ``facial`` tag's agent)."""
    root = profile.tag_agent("facial") if "facial" in profile.tags else None
    if root is None:
        return frozenset({"facial", "brows", "eyes"} & set(profile.tags))
    out = set()
    for kind in profile.tags:
        agent = profile.tag_agent(kind)
        if agent is not None and (agent == root or root in profile.ancestors.get(agent, ())):
            out.add(kind)
    return frozenset(out)


@dataclass(frozen=True, slots=True)
class BaselineSentence:
    """One sentence of the spoken text with its emotion tags and its other tags."""

    start: int
    end: int
    emotions: tuple[Tag, ...]
    actions: tuple[Tag, ...]


def baseline_sentences(scenario: Scenario, profile: Profile) -> list[BaselineSentence]:
    """Every sentence with the tags that fire on its words (pauses left out)."""
    emotion = emotion_tag_types(profile)
    spans = sentence_spans(scenario.text)
    found: list[tuple[list[Tag], list[Tag]]] = [([], []) for _ in spans]
    for tag in scenario.tags:
        if tag.action.type == "pause" or not spans:
            continue
        i = 0
        while i < len(spans) - 1 and tag.offset >= spans[i][1]:
            i += 1
        (found[i][0] if tag.action.type in emotion else found[i][1]).append(tag)
    return [
        BaselineSentence(a, b, tuple(e), tuple(o))
        for (a, b), (e, o) in zip(spans, found, strict=True)
    ]


def check_baseline(scenario: Scenario, profile: Profile) -> list[Diagnostic]:
    """An error per sentence without exactly one emotion tag and one other action tag."""
    out: list[Diagnostic] = []
    for s in baseline_sentences(scenario, profile):
        line, col = _source_position(scenario, s.start)
        quote = _quote(scenario.text[s.start : s.end])
        for code, tags, what in (
            ("baseline-emotion", s.emotions, "emotion tag"),
            ("baseline-action", s.actions, "other action tag"),
        ):
            if len(tags) == 1:
                continue
            named = ", ".join(t.canonical for t in tags) if tags else "none"
            fix = f"keep one of {named}" if len(tags) > 1 else f"add one {what} before '{quote}'"
            out.append(
                Diagnostic(
                    "error",
                    code,
                    f"sentence '{quote}' has {len(tags)} {what}s ({named}); the baseline "
                    f"format needs exactly one {what} per sentence",
                    line,
                    col,
                    fix,
                )
            )
    return out


def _quote(sentence: str, limit: int = 40) -> str:
    flat = " ".join(sentence.split())
    return flat if len(flat) <= limit else flat[: limit - 1] + "…"


def _source_position(scenario: Scenario, offset: int) -> tuple[int, int]:
    """1-based line and column in the source of the spoken text's ``offset``."""
    src = offset
    for start, end in scenario.spans:  # removed tag spans, in source order
        if start <= src:
            src += end - start
        else:
            break
    before = scenario.source[:src]
    line = before.count("\n") + 1
    col = src - (before.rfind("\n") + 1) + 1
    return line, col
