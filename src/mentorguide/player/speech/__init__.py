"""Speech engines: the timing model (no voice, any clock) and espeak-ng (real speech).

Both implement :class:`mentorguide.protocols.SpeechEngine` and add ``prepare``, which
returns the :class:`SpeechPlan` (every mark's and word's time, and the pauses) before
speech starts, so the player can send long actions early and record the pauses. :func:`open_speech` picks one by name.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from mentorguide.player.speech.espeak import EspeakEngine, build_ssml, espeak_available
from mentorguide.player.speech.pauses import PAUSE_THRESHOLD, pauses_from_onsets
from mentorguide.player.speech.plan import Pause, SpeechPlan, Word, anchor_word, split_words
from mentorguide.player.speech.timing_model import LANGUAGE_RATES, LanguageRate, TimingModel
from mentorguide.protocols import Clock, SpeechEngine

__all__ = [
    "LANGUAGE_RATES",
    "PAUSE_THRESHOLD",
    "SPEECH_ENGINES",
    "EspeakEngine",
    "LanguageRate",
    "Pause",
    "SpeechPlan",
    "TimingModel",
    "Word",
    "anchor_word",
    "build_ssml",
    "espeak_available",
    "open_speech",
    "pauses_from_onsets",
    "split_words",
]

SPEECH_ENGINES: tuple[str, ...] = ("model", "espeak")
"""Names :func:`open_speech` accepts: the timing model and espeak-ng."""


def open_speech(
    name: str,
    clock: Clock,
    *,
    wav: str | Path | None = None,
    notice: Callable[[str], None] | None = None,
    words: bool = True,
) -> SpeechEngine:
    """The speech engine called ``name`` (``model`` or ``espeak``) on ``clock``.

    ``words=False`` leaves word events out while speaking (only marks matter to the
    player; a live view wants the words). ``espeak`` raises :class:`~mentorguide.errors.SpeechUnavailable` with the install
    line when ``libespeak-ng.so.1`` is missing.
    """
    if name == "model":
        return TimingModel(clock, words=words)
    if name == "espeak":
        if not espeak_available():
            from mentorguide.errors import SpeechUnavailable
            from mentorguide.player.speech.espeak import INSTALL_HINT

            raise SpeechUnavailable(
                f"espeak-ng: libespeak-ng.so.1 is not installed; install it with: {INSTALL_HINT}, "
                "or use --speech model"
            )
        return EspeakEngine(clock, wav=wav, notice=notice, words=words)
    raise ValueError(f"speech engine '{name}': expected one of {', '.join(SPEECH_ENGINES)}")
