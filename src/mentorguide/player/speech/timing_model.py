"""A speech engine without a voice: word times from a language-aware timing model.

Used where no TTS is wanted (tests, experiments, virtual-time runs, a silent robot) and
as the rate reference of the espeak-ng engine. Words take ``60 / wpm`` seconds scaled by
their syllable count relative to the language's mean (Russian ~127 wpm, English ~155
wpm), punctuation adds ≈0.2 s after ``, ; : —`` and ≈0.4 s after ``. ! ?``, and
``<pause:…>`` adds exactly what is written. The plan is a pure function of the
utterance, so it is deterministic; :meth:`TimingModel.speak` replays it on the clock,
which makes it work the same in virtual and in real time.
"""

from __future__ import annotations

import re
from bisect import bisect_left, bisect_right
from collections.abc import Mapping
from dataclasses import dataclass
from operator import attrgetter

from mentorguide.player.speech.plan import _WORD, SpeechPlan, Word, _EventTwin, _speech_event
from mentorguide.protocols import Clock, SpeechEvent, SpeechListener, Utterance
from mentorguide.trace import round6

__all__ = [
    "LANGUAGE_RATES",
    "SPIN",
    "LanguageRate",
    "TimingModel",
    "replay_plan",
    "word_seconds",
]


@dataclass(frozen=True, slots=True)
class LanguageRate:
    """Speaking rate of a language: words per minute for a word of mean length."""

    wpm: float
    mean_syllables: float


LANGUAGE_RATES: Mapping[str, LanguageRate] = {
    "en": LanguageRate(wpm=155.0, mean_syllables=1.5),
    "ru": LanguageRate(wpm=127.0, mean_syllables=2.5),
}
"""Rates by language code (``en``, ``ru``); an unknown language uses English's."""

_VOWELS = "aeiouyàáâäãåæèéêëìíîïòóôöõøœùúûüýÿаеёиоуыэюяієї"
_VOWEL_GROUP = re.compile(f"[{_VOWELS}]+")
_DIGIT = re.compile(r"\d")
_STOP = re.compile(r"[.!?…]")
_COMMA = re.compile(r"[,;:—–]| - ")
_SPLIT_WORDS = re.compile(f"({_WORD.pattern}+)")
"""``split`` gives gap, word, gap, …, word, tail: between two of ``_WORD``'s matches is
only non-word text (a list of strings, where ``findall`` of gap + word made a tuple each).
Its last repeat is possessive (``*+``): nothing follows it, so the matches are the same,
without the state kept for backtracking (a fifth cheaper)."""
_SPLIT_ASCII = re.compile(_SPLIT_WORDS.pattern, re.ASCII)
"""The same on an ASCII text (``\\w`` is then the same set), a fifth cheaper again."""
_ASCII_VOWEL_RUNS = bytes(97 if chr(i) in _VOWELS else 32 for i in range(128)) + bytes(128)
"""``bytes.translate`` table for ASCII: a vowel → ``a``, anything else → a space."""


def _syllables(word: str, language: str) -> float:
    """Syllables in a word: vowel groups (English silent final e), ~1.2 per digit."""
    lower = word.lower()
    if lower.isascii():  # the vowel groups by bytes methods: 2/3 of the regex's cost
        groups = (b" " + lower.encode().translate(_ASCII_VOWEL_RUNS)).count(b" a")
    else:
        groups = len(_VOWEL_GROUP.findall(lower))
    if groups > 1 and lower[-1] == "e" and language == "en" and lower[-2] != "l":
        groups -= 1
    if lower.isalpha():  # letters are no digits
        return groups if groups > 1 else 1.0
    syllables = groups + 1.2 * len(_DIGIT.findall(lower))
    return syllables if syllables > 1.0 else 1.0


def word_seconds(text: str, rate: LanguageRate, language: str, min_word: float = 0.12) -> float:
    """How long a word takes at ``rate``: ``60 / wpm`` scaled by its syllables relative
    to the language's mean, at least ``min_word``."""
    seconds = 60.0 / rate.wpm * _syllables(text, language) / rate.mean_syllables
    return max(min_word, seconds)


def _gap_pause(gap: str, comma_pause: float, stop_pause: float) -> float:
    """The pause punctuation in the gap between two words asks for."""
    if not gap or gap.isspace():
        return 0.0
    if _STOP.search(gap):
        return stop_pause
    if _COMMA.search(gap):
        return comma_pause
    return 0.0


class TimingModel:
    """Speaks an utterance silently on ``clock``, reporting start/word/mark/end events.

    ``speed`` scales the whole rate (2.0 = twice as fast); ``rates`` overrides the
    per-language table; ``min_word`` bounds a word's time from below. ``words=False``
    leaves ``word`` events out of :meth:`speak` (the plan keeps them): the player needs
    only marks, and a virtual-time run is ~4× cheaper without a timer per word.
    """

    def __init__(
        self,
        clock: Clock,
        *,
        rates: Mapping[str, LanguageRate] | None = None,
        comma_pause: float = 0.2,
        stop_pause: float = 0.4,
        speed: float = 1.0,
        min_word: float = 0.12,
        words: bool = True,
    ) -> None:
        if speed <= 0:
            raise ValueError(f"TimingModel: speed must be > 0 (got {speed})")
        self.clock = clock
        self.rates: Mapping[str, LanguageRate] = dict(rates or LANGUAGE_RATES)
        self.comma_pause = comma_pause
        self.stop_pause = stop_pause
        self.speed = speed
        self.min_word = min_word
        self.words = words
        self._last: SpeechPlan | None = None  # prepare() then speak() plan once

    def rate(self, language: str) -> LanguageRate:
        """The rate for ``language`` (``ru-RU`` → ``ru``), English's when unknown."""
        base = language.split("-")[0].split("_")[0].lower()
        return self.rates.get(base) or self.rates.get("en") or LANGUAGE_RATES["en"]

    def word_duration(self, word: Word, language: str) -> float:
        return word_seconds(word.text, self.rate(language), language, self.min_word) / self.speed

    def plan(self, utterance: Utterance) -> SpeechPlan:
        """Every word's and mark's time (seconds from speech start) and the duration."""
        last = self._last
        if last is not None and last.utterance == utterance:
            return last
        self._last = self._compute(utterance)
        return self._last

    def _compute(self, utterance: Utterance) -> SpeechPlan:
        text = utterance.text
        language = utterance.language
        speed = self.speed
        comma_pause, stop_pause = self.comma_pause, self.stop_pause
        pauses = sorted(utterance.pauses)
        n_pauses = len(pauses)
        starts: list[float] = []
        ends: list[int] = []  # each word's end offset, for the marks' anchors
        events: list[SpeechEvent] = []
        silences: list[tuple[float, float]] = []  # from a word's end to the next start
        t = 0.0
        pi = 0
        never = len(text) + 1  # past every word's end: no pause left (an int, as offsets are)
        next_pause = pauses[0][0] if pauses else never
        rate = self.rate(language)
        min_word = self.min_word
        per_syllable, mean_syllables = 60.0 / rate.wpm, rate.mean_syllables
        # within this plan a text repeats its words and its gaps: each worked out once
        seconds: dict[str, float] = {}
        gap_pauses: dict[str, float] = {}  # a gap's pause / speed
        word_end = 0.0  # when the previous word ended
        w_end = 0
        # one pass over the text: each word with the gap before it (_WORD's own matches)
        parts = iter((_SPLIT_ASCII if text.isascii() else _SPLIT_WORDS).split(text))
        # (the tail after the last word is left unpaired)
        for gap, word in zip(parts, parts, strict=False):
            w_start = w_end + len(gap)
            w_end = w_start + len(word)
            if events:  # (the gap before the first word asks for no pause)
                pause = gap_pauses.get(gap)
                if pause is None:
                    pause = gap_pauses[gap] = _gap_pause(gap, comma_pause, stop_pause) / speed
                t += pause
            while next_pause < w_end:
                t += max(0.0, pauses[pi][1])
                pi += 1
                next_pause = pauses[pi][0] if pi < n_pauses else never
            if t - word_end > 1e-6 and events:
                silences.append((round6(word_end), round6(t - word_end)))
            starts.append(t)
            ends.append(w_end)
            # _speech_event("word", t, None, w_start, w_end - w_start) inlined: once a word
            event = _EventTwin()
            event.kind = "word"
            event.t = t
            event.name = None
            event.offset = w_start
            event.length = w_end - w_start
            event.__class__ = SpeechEvent
            events.append(event)
            took = seconds.get(word)
            if took is None:  # what word_duration gives, worked out once per word text
                syllables = _syllables(word, language)  # word_seconds, without its frame
                took = per_syllable * syllables / mean_syllables
                if not took > min_word:  # max(min_word, took), without the call
                    took = min_word
                took /= speed
                seconds[word] = took
            t += took
            word_end = t
        while pi < n_pauses:
            t += max(0.0, pauses[pi][1])
            pi += 1
        duration = t
        if events:
            if duration - word_end > 1e-6:
                silences.append((round6(word_end), round6(duration - word_end)))
        elif duration > 0:
            silences.append((0.0, duration))
        marks: list[SpeechEvent] = []
        n_words = len(ends)
        for mark in utterance.marks:
            anchor = bisect_right(ends, mark.offset)  # anchor_word's rule
            at = starts[anchor] if anchor < n_words else duration
            marks.append(_speech_event("mark", at, mark.name, mark.offset))
        return SpeechPlan(
            utterance, duration, _merge(marks, events, starts), pauses=tuple(silences)
        )

    async def prepare(self, utterance: Utterance) -> SpeechPlan:
        """The plan :meth:`speak` will follow (for the player's early cues)."""
        return self.plan(utterance)

    async def speak(self, utterance: Utterance, listener: SpeechListener) -> None:
        """Report ``start``, each word and mark at its planned time, then ``end``."""
        await replay_plan(self.clock, self.plan(utterance), listener, words=self.words)


def _merge(
    marks: list[SpeechEvent], words: list[SpeechEvent], starts: list[float]
) -> tuple[SpeechEvent, ...]:
    """Events in time order; at equal times a mark comes before its word. ``starts``
    are the words' times: in order (the usual case), the words need no sort."""
    if starts != sorted(starts):
        keyed = [(e.t, 0, i, e) for i, e in enumerate(marks)]
        keyed += [(e.t, 1, i, e) for i, e in enumerate(words)]
        keyed.sort(key=lambda item: item[:3])
        return tuple(item[3] for item in keyed)
    out: list[SpeechEvent] = []
    j = 0
    for mark in sorted(marks, key=_time):  # stable: marks of one time in their order
        k = bisect_left(starts, mark.t, j)  # the words before it
        out += words[j:k]
        out.append(mark)
        j = k
    out += words[j:]
    return tuple(out)


_time = attrgetter("t")


SPIN = 0.002
"""Seconds before a real-time cue at which the replay stops sleeping and yields to the
loop until the moment: an asyncio timer alone is up to ~2 ms late (epoll rounds its
timeout to whole milliseconds), yielding costs a little CPU and lands within microseconds."""


async def _sleep_precisely(clock: Clock, at: float) -> None:
    """Sleep until ``at`` on a real-time clock: a timer to ``SPIN`` before, then yields."""
    if at - clock.now() > SPIN:
        await clock.sleep_until(at - SPIN)
    while clock.now() < at:
        await clock.sleep(0)  # a yield: other tasks run, the loop's clock moves on


async def replay_plan(
    clock: Clock, plan: SpeechPlan, listener: SpeechListener, *, words: bool = True
) -> None:
    """Report a plan's events on ``clock``, relative to now; cancelling stops at once.
    ``words=False`` reports only start, marks and end.

    On a real-time loop the last ``SPIN`` seconds before each event are spent yielding,
    so events land within microseconds of their time; virtual time needs no such care
    (and sleeps on the clock itself, a coroutine level less an event).
    """
    precise = getattr(clock, "is_virtual", True) is False
    t0 = clock.now()
    listener(_speech_event("start", t0))
    for event in plan.events:
        kind = event.kind
        if not words and kind == "word":
            continue
        at = t0 + event.t
        if precise:
            await _sleep_precisely(clock, at)
        else:
            await clock.sleep_until(at)
        listener(_speech_event(kind, at, event.name, event.offset, event.length))
    end = t0 + plan.duration
    if precise:
        await _sleep_precisely(clock, end)
    else:
        await clock.sleep_until(end)
    listener(_speech_event("end", end))
