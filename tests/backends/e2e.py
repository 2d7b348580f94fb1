"""Shared end-to-end driver: play a corpus scenario on a remote backend, real time."""

from __future__ import annotations

from mentorguide.clock import RealClock
from mentorguide.control import Dispatcher
from mentorguide.language import parse
from mentorguide.player.player import Player, PlayResult
from mentorguide.profile import Profile
from mentorguide.protocols import Actuator, SpeechEngine
from mentorguide.tour import Corpus
from mentorguide.trace import Trace

EXHIBIT = "soft_gripper"


async def play_scenario(
    actuator: Actuator, speech: SpeechEngine, profile: Profile, corpus: Corpus, clock: RealClock
) -> PlayResult:
    exhibit = corpus.get(EXHIBIT)
    assert exhibit.scenario is not None
    scenario = parse(exhibit.scenario, profile, corpus.tour)
    assert not scenario.has_errors, scenario.diagnostics
    trace = Trace()
    dispatcher = Dispatcher(profile, actuator, clock=clock, trace=trace, tour=corpus.tour, seed=1)
    player = Player(dispatcher, speech, clock=clock, trace=trace, settle_timeout=30.0)
    return await player.play(scenario, language=exhibit.exhibit.language)
