"""Where words and marks fall in spoken text, and the timed plan a speech engine follows.

Both engines share these rules so a tag lands on the same word whichever engine speaks:
a word is a run of letters/digits (``MENTOR-1``, ``don't`` and ``1.5`` count as one); a
mark fires at the onset of its *anchor word*, the first word that ends after the mark's
offset (a mark written inside a word belongs to that word, never splits it); a mark
after the last word fires at the end of speech.
"""

from __future__ import annotations

import re
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

from mentorguide._twin import slots_twin
from mentorguide.protocols import SpeechEvent, Utterance

__all__ = [
    "Pause",
    "SpeechPlan",
    "Word",
    "anchor_word",
    "mark_insert_position",
    "split_words",
]

_WORD = re.compile(r"\w+(?:[-'’.,:]\w+)*")


@dataclass(frozen=True, slots=True)
class Word:
    """A spoken word: characters ``start`` (inclusive) to ``end`` (exclusive) of the text."""

    start: int
    end: int
    text: str


_WordTwin = slots_twin(Word)
_EventTwin = slots_twin(SpeechEvent)


def _speech_event(
    kind: str,
    t: float,
    name: str | None = None,
    offset: int | None = None,
    length: int | None = None,
) -> SpeechEvent:
    """``SpeechEvent(kind, t, name, offset, length)``, built through its slots twin."""
    event = _EventTwin()
    event.kind = kind
    event.t = t
    event.name = name
    event.offset = offset
    event.length = length
    event.__class__ = SpeechEvent
    return event  # type: ignore[no-any-return]


def split_words(text: str) -> tuple[Word, ...]:
    """The words of ``text`` in order (punctuation and white space are not words)."""
    words: list[Word] = []
    for m in _WORD.finditer(text):
        word = _WordTwin()  # Word(start, end, text), see mentorguide._twin
        word.start, word.end = m.span()
        word.text = m.group()
        word.__class__ = Word
        words.append(word)
    return tuple(words)


def anchor_word(
    words: tuple[Word, ...], offset: int, ends: Sequence[int] | None = None
) -> int | None:
    """Index of the word a mark at ``offset`` fires on, or ``None`` after the last word.

    ``ends`` (the words' end offsets) may be passed to save rebuilding it per mark.
    """
    if ends is None:
        ends = [w.end for w in words]
    k = bisect_right(ends, offset)
    return k if k < len(words) else None


def mark_insert_position(text: str, words: tuple[Word, ...], offset: int) -> int:
    """Where a mark at ``offset`` goes in text for a TTS engine: the white space before
    its anchor word's token (before an opening quote or bracket), never inside a word."""
    k = anchor_word(words, offset)
    if k is None:
        return len(text)
    floor = words[k - 1].end if k > 0 else 0
    i = words[k].start
    while i > floor and not text[i - 1].isspace():
        i -= 1
    return i


Pause = tuple[float, float]
"""A silence inside speech: (seconds from speech start, length in seconds)."""


@dataclass(frozen=True, slots=True)
class SpeechPlan:
    """The timed plan of one utterance: ``word`` and ``mark`` events with ``t`` in seconds
    from speech start, in the order an engine reports them, and the speech's duration.

    ``pauses`` are the silences inside the speech (punctuation pauses, ``<pause:…>``) as
    (start, seconds) in time order, when the engine knows them; ``None`` = unknown (the
    player then estimates them from the gaps between word onsets, see
    :func:`~mentorguide.player.speech.pauses.pauses_from_onsets`).
    """

    utterance: Utterance
    duration: float
    events: tuple[SpeechEvent, ...]
    pauses: tuple[Pause, ...] | None = None

    @property
    def marks(self) -> tuple[SpeechEvent, ...]:
        return tuple(e for e in self.events if e.kind == "mark")

    @property
    def words(self) -> tuple[SpeechEvent, ...]:
        return tuple(e for e in self.events if e.kind == "word")

    def mark_times(self) -> dict[str, float]:
        """Seconds from speech start at which each mark fires, by mark name."""
        return {e.name: e.t for e in self.events if e.kind == "mark" and e.name is not None}
