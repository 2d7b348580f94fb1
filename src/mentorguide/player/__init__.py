"""The scenario player: speech-synchronised cues.

:class:`Player` speaks a scenario through a speech engine (:mod:`.speech`: the timing
model or espeak-ng) and sends each tag to a controller on its word; :func:`play_text`
and :func:`run` do the whole thing (robot backend, controller, trace) in one call.
"""

from mentorguide.player.live import LiveView
from mentorguide.player.player import Player, PlayResult, PreparingSpeechEngine
from mentorguide.player.session import (
    SYSTEMS,
    ControllerFactory,
    available_systems,
    controller_factory,
    default_tour,
    detect_language,
    play_on,
    play_text,
    run,
)
from mentorguide.player.speech import (
    EspeakEngine,
    SpeechPlan,
    TimingModel,
    open_speech,
)
from mentorguide.player.summary import PlaySummary, summarize
from mentorguide.player.timeline import Cue, Timeline, is_long_action

__all__ = [
    "SYSTEMS",
    "ControllerFactory",
    "Cue",
    "EspeakEngine",
    "LiveView",
    "PlayResult",
    "PlaySummary",
    "Player",
    "PreparingSpeechEngine",
    "SpeechPlan",
    "Timeline",
    "TimingModel",
    "available_systems",
    "controller_factory",
    "default_tour",
    "detect_language",
    "is_long_action",
    "open_speech",
    "play_on",
    "play_text",
    "run",
    "summarize",
]
