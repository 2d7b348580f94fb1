"""Speech pauses when an engine does not say where they are: estimated from word onsets.

The metrics need to know when the robot is silent inside its speech (SPEC §7, silent
animation). The timing model and espeak-ng put the pauses in their plan; a speech
service that reports only word onsets (or a plan without ``pauses``) gets them estimated
here: each word is expected to last what the timing model gives it at the language's
rate, and whatever is left until the next onset (or the end of speech) counts as a pause
when it is longer than :data:`PAUSE_THRESHOLD`.
"""

from __future__ import annotations

from collections.abc import Sequence

from mentorguide.player.speech.plan import Pause
from mentorguide.player.speech.timing_model import LANGUAGE_RATES, word_seconds

__all__ = ["PAUSE_THRESHOLD", "expected_end", "pauses_from_onsets"]

PAUSE_THRESHOLD = 0.15
"""Seconds of unexplained gap after a word's expected end that count as a pause: above
the spread of word lengths around the rate model, below the ≈0.2 s comma pause."""


def expected_end(onset: float, word: str, language: str) -> float:
    """When a word spoken from ``onset`` is expected to end (timing-model rate)."""
    base = language.split("-")[0].split("_")[0].lower()
    rate = LANGUAGE_RATES.get(base, LANGUAGE_RATES["en"])
    return onset + word_seconds(word, rate, base)


def pauses_from_onsets(
    words: Sequence[tuple[float, str]],
    duration: float,
    language: str,
    *,
    threshold: float = PAUSE_THRESHOLD,
) -> tuple[Pause, ...]:
    """Pauses (start, seconds) from (onset, word text) pairs in time order and the
    speech's duration (all seconds from speech start)."""
    out: list[Pause] = []
    for k, (onset, word) in enumerate(words):
        end = expected_end(onset, word, language)
        nxt = words[k + 1][0] if k + 1 < len(words) else duration
        if nxt - end > threshold:
            out.append((round(end, 6), round(nxt - end, 6)))
    if not words and duration > 0:
        out.append((0.0, duration))
    return tuple(out)
