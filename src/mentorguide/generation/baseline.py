"""The baseline annotation stage (SPEC §8; the paper's baseline prompt), offline and repair.

The paper's baseline system tags the *same narrative* with exactly one emotion tag and
one other action tag per sentence, from the same catalog plus the default behaviours as
explicit tags (``<turn:audience>``, ``<look:listener>``, a neutral pose), and after a
prominent action prefers one returning to neutral. :func:`enforce_baseline` makes any
parsed scenario follow that rule (keeps each sentence's first emotion and first other
tag, drops the rest, fills what is missing at the sentence's start);
:func:`tag_baseline_narrative` is the offline stage: the offline rules' choices per
sentence (:func:`~mentorguide.generation.offline.tag_narrative`), made to follow the
rule, both tags at the start of the sentence as in the corpus's ``baseline.txt``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mentorguide.generation.catalog import default_tags
from mentorguide.generation.offline import OfflineWords, tag_narrative
from mentorguide.language import Scenario, Tag, parse
from mentorguide.language.baseline import baseline_sentences
from mentorguide.profile import Profile

__all__ = ["BaselineRepair", "enforce_baseline", "tag_baseline_narrative"]

_PROMINENT = frozenset({"anim", "exh"})


@dataclass(frozen=True)
class BaselineRepair:
    """The text in the baseline format and what had to change (``kept`` tags unchanged)."""

    text: str
    dropped: tuple[str, ...]
    added: tuple[str, ...]


def _prominent(tag: Tag) -> bool:
    action = tag.action
    if action.type in _PROMINENT:
        return True
    return action.type == "pose" and action.params()[-1] != "neutral"


def _neutral_after(tag: Tag | None, defaults: Sequence[str], turn: int) -> str:
    """The default behaviour that undoes ``tag`` (or the next one in rotation)."""
    others = [d for d in defaults if not d.startswith("<facial:")] or list(defaults)
    if tag is not None:
        action = tag.action
        agent = str(action.params()[0]) if action.type in ("pose", "anim") else None
        for d in others:
            if agent is not None and d.startswith(f"<pose:{agent};"):
                return d
            if action.type in ("exh", "turn") and d.startswith("<turn:"):
                return d
    return others[turn % len(others)]


def enforce_baseline(
    scenario: Scenario, profile: Profile, *, to_start: bool = False
) -> BaselineRepair:
    """``scenario`` with exactly one emotion and one other tag per sentence.

    Keeps each sentence's first emotion tag and first other tag where they are (at the
    sentence's start with ``to_start``), drops the others, and adds what is missing at
    the sentence's start: ``<facial:neutral>`` (the emotion agent's default) for the
    emotion, a default behaviour for the action (the one undoing the previous sentence's
    prominent action, else the next in rotation). Pauses stay where they are.
    """
    defaults = default_tags(profile)
    neutral_face = next((d for d in defaults if d.startswith("<facial:")), "<facial:neutral>")
    placements: list[tuple[int, int, str]] = []  # (offset, order, tag)
    dropped: list[str] = []
    added: list[str] = []
    previous: Tag | None = None
    for n, s in enumerate(baseline_sentences(scenario, profile)):
        chosen: list[tuple[Tag | None, str]] = []
        for tags, fill in (
            (s.emotions, neutral_face),
            (s.actions, None),
        ):
            if tags:
                chosen.append((tags[0], tags[0].canonical))
                dropped += [t.canonical for t in tags[1:]]
            else:
                tag = (
                    fill
                    if fill is not None
                    else _neutral_after(
                        previous if previous is not None and _prominent(previous) else None,
                        defaults,
                        n,
                    )
                )
                chosen.append((None, tag))
                added.append(tag)
        for order, (kept, tag) in enumerate(chosen):
            offset = s.start if kept is None or to_start else kept.offset
            placements.append((offset, order if to_start or kept is None else 2 + kept.index, tag))
        previous = s.actions[0] if s.actions else None
    for pause in scenario.tags:
        if pause.action.type == "pause":
            placements.append((pause.offset, -1, pause.canonical))
    placements.sort(key=lambda p: (p[0], p[1]))
    out: list[str] = []
    prev = 0
    text = scenario.text
    for offset, _, tag in placements:
        out.append(text[prev:offset])
        out.append(tag + " ")
        prev = offset
    out.append(text[prev:])
    return BaselineRepair("".join(out), tuple(dropped), tuple(added))


def tag_baseline_narrative(
    narrative: str,
    *,
    profile: Profile,
    exhibit_id: str,
    exhibit_ids: Sequence[str] = (),
    words: OfflineWords | None = None,
    language: str = "en",
) -> str:
    """The offline baseline stage: the offline rules' tags, one emotion and one other per
    sentence, both at the sentence's start (text unchanged)."""
    tagged = tag_narrative(
        narrative,
        profile=profile,
        exhibit_id=exhibit_id,
        exhibit_ids=exhibit_ids,
        words=words,
        language=language,
    )
    return enforce_baseline(parse(tagged, profile), profile, to_start=True).text
