"""The cue timeline: which tag fires on which speech mark, and when it is sent.

A scenario's non-pause tags become :class:`Cue` s, one per speech mark (``t<index>``).
When the speech engine can plan ahead (both built-in engines can), each cue knows its
planned speech time before speech starts, and a *long* action (by default an animation
or an exhibit interaction, which need time to get going) may be sent ``lead`` seconds
early, as the paper's placement rules intend; everything else is sent when its mark is
reached. Pause tags are speech (silence), not cues.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from mentorguide._twin import slots_twin
from mentorguide.language import Action, Pause, Scenario, Tag
from mentorguide.player.speech.plan import SpeechPlan

__all__ = ["LONG_ACTION_TYPES", "Cue", "Timeline", "is_long_action", "mark_name"]

LONG_ACTION_TYPES: frozenset[str] = frozenset({"anim", "exh"})
"""Tag types the default :func:`is_long_action` treats as long (sent early by a lead)."""


def is_long_action(action: Action) -> bool:
    """Whether an action takes long enough to deserve an early start (anim, exh)."""
    return action.type in LONG_ACTION_TYPES


def mark_name(tag: Tag) -> str:
    """The speech mark a tag fires on (as in :meth:`Scenario.utterance`)."""
    return f"t{tag.index}"


@dataclass(frozen=True, slots=True)
class Cue:
    """One tag to send: on mark ``mark``, at ``planned`` seconds after speech start
    (``None`` until the engine reports it), ``lead`` seconds early."""

    tag: Tag
    mark: str
    planned: float | None = None
    lead: float = 0.0

    @property
    def send_at(self) -> float | None:
        """Seconds after speech start to send it, when known ahead."""
        if self.planned is None:
            return None
        at = self.planned - self.lead
        return at if at > 0.0 else 0.0  # max(0.0, at), without the call

    @property
    def early(self) -> bool:
        """Sent before its mark (by a positive lead, with the time known)."""
        send_at = self.send_at
        return send_at is not None and self.planned is not None and send_at < self.planned


_CueTwin = slots_twin(Cue)


@dataclass(frozen=True, slots=True)
class Timeline:
    """The cues of one scenario, in tag order."""

    cues: tuple[Cue, ...]

    @classmethod
    def build(
        cls,
        scenario: Scenario,
        plan: SpeechPlan | None = None,
        *,
        lead: float = 0.0,
        is_long: Callable[[Action], bool] = is_long_action,
    ) -> Timeline:
        """Cues for ``scenario``; ``plan`` (if any) gives their times, ``lead`` applies
        to the actions ``is_long`` selects."""
        if lead < 0:
            raise ValueError(f"Timeline: lead must be >= 0 seconds (got {lead})")
        times = plan.mark_times() if plan is not None else {}
        cues: list[Cue] = []
        for tag in scenario.tags:
            action = tag.action
            if isinstance(action, Pause):
                continue
            cue = _CueTwin()  # Cue(tag, mark_name(tag), planned, lead), see mentorguide._twin
            cue.tag = tag
            cue.mark = name = mark_name(tag)
            cue.planned = times.get(name)
            cue.lead = lead if is_long(action) else 0.0
            cue.__class__ = Cue
            cues.append(cue)
        return cls(tuple(cues))

    def __iter__(self) -> Iterator[Cue]:
        return iter(self.cues)

    def __len__(self) -> int:
        return len(self.cues)

    def by_mark(self) -> dict[str, Cue]:
        return {c.mark: c for c in self.cues}

    def instants(self, text: str) -> dict[str, tuple[Cue, ...]]:
        """Each cue's mark → the cues sent at the same instant (SPEC §4 rule 6), in order.

        Cues with a planned time: those with the same send time. Cues without one (no
        plan, or not in this segment's plan): consecutive ones whose tags have only white
        space or punctuation between them in ``text`` (the spoken text the offsets
        index), so they fire on one word.
        """
        groups: list[list[Cue]] = []
        by_time: dict[float, list[Cue]] = {}
        last: Cue | None = None
        for c in self.cues:
            if c.planned is not None:
                at = c.send_at or 0.0
                if at not in by_time:
                    by_time[at] = []
                    groups.append(by_time[at])
                by_time[at].append(c)
            elif last is not None and not any(
                ch.isalnum() for ch in text[last.tag.offset : c.tag.offset]
            ):
                groups[-1].append(c)
            else:
                groups.append([c])
            last = c if c.planned is None else None
        out: dict[str, tuple[Cue, ...]] = {}
        for group in groups:
            members = tuple(group)
            for c in members:
                out[c.mark] = members
        return out

    @property
    def early_cues(self) -> tuple[Cue, ...]:
        """Cues sent ahead of their marks, in sending order."""
        early = [c for c in self.cues if c.early]
        early.sort(key=lambda c: c.send_at or 0.0)
        return tuple(early)
