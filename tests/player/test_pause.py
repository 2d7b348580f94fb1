"""Pause and resume at sentence boundaries, built into the player (SPEC §11)."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import pytest

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.language import parse
from mentorguide.operator import CommandResult
from mentorguide.player import Player, PlayResult
from mentorguide.player.speech import EspeakEngine, TimingModel, espeak_available
from mentorguide.profile import Profile, load_profile
from mentorguide.protocols import SpeechEvent, Utterance
from mentorguide.tour import Corpus, Tour

TEXT = (
    "Hello and welcome to the robotics lab. <anim:right_arm;wave;1> This is the second "
    "sentence, with a <facial:joy> happy tag. Third one <look:listener> is here."
)
SPOKEN = parse(TEXT, load_profile("mentor1")).text
SECOND = SPOKEN.index("This")


@pytest.fixture(scope="module")
def tour(corpus: Corpus) -> Tour:
    return corpus.tour


def _run(
    profile: Profile,
    tour: Tour,
    script: list[tuple[float, str]],
    text: str = TEXT,
    results: list[CommandResult] | None = None,
    lead: float = 0.0,
    engine: Callable[[LoopClock], Any] = TimingModel,
    wait_start: bool = True,
) -> tuple[PlayResult, list[SpeechEvent]]:
    """Play ``text`` with ``script`` of (clock time after speech start, verb)."""
    speech: list[SpeechEvent] = []

    async def main() -> PlayResult:
        clock = LoopClock()
        from mentorguide.trace import Trace

        trace = Trace(clock.now)
        robot = SimRobot(profile)
        dispatcher = Dispatcher(profile, robot, clock=clock, trace=trace, tour=tour, seed=1)
        player = Player(
            dispatcher, engine(clock), clock=clock, trace=trace, on_speech=speech.append, lead=lead
        )
        task = asyncio.create_task(player.play(parse(text, profile, tour)))

        async def operate() -> None:
            while wait_start and not any(e.kind == "start" for e in speech):
                await asyncio.sleep(0)  # an espeak synthesis may take (virtual) time
            for at, verb in script:
                await clock.sleep_until(at)
                if verb == "preempt":
                    await player.preempt()
                    continue
                result = player.pause() if verb == "pause" else player.resume()
                if results is not None:
                    results.append(result)

        op = asyncio.create_task(operate())
        result = await task
        op.cancel()
        return result

    return VirtualClock().run(main()), speech


def _ev(result: PlayResult, kind: str) -> list[dict[str, Any]]:
    return [e for e in result.events if e["event"] == kind]


def _requests(result: PlayResult) -> dict[str, dict[str, Any]]:
    return {e["action"]: e for e in _ev(result, "request") if e.get("source") == "scenario"}


def _plan(text: str, profile: Profile, tour: Tour) -> Any:
    return TimingModel(VirtualClock()).plan(parse(text, profile, tour).utterance("en"))


def test_pause_mid_word_stops_at_the_sentence_end_and_resume_replans(
    profile: Profile, tour: Tour
) -> None:
    results: list[CommandResult] = []
    result, _ = _run(profile, tour, [(0.5, "pause"), (6.0, "resume")], results=results)
    assert [r.code for r in results] == ["accepted", "accepted"]
    full = _plan(TEXT, profile, tour)
    # speech stops where the first sentence's last word ends (the '.' pause starts)
    lab = SPOKEN.index("lab")
    lab_onset = next(w.t for w in full.words if w.offset == lab)
    stop = min(s for s, _ in full.pauses if s >= lab_onset)
    (pause,) = _ev(result, "pause")
    assert pause["t"] == pytest.approx(stop)
    assert pause["offset"] == SECOND
    (resume,) = _ev(result, "resume")
    assert resume["t"] == pytest.approx(6.0) and resume["offset"] == SECOND
    # nothing of the second sentence was said or sent while paused
    words = [e for e in _ev(result, "speech_mark") if e.get("mark") == "word"]
    assert all(e["t"] <= stop + 1e-9 or e["t"] >= 6.0 - 1e-9 for e in words)
    assert all(e["offset"] >= SECOND for e in words if e["t"] >= 6.0 - 1e-9)
    assert all(SPOKEN[e["offset"] : e["offset"] + e["length"]] == e["text"] for e in words)
    # every later tag fires on its word at its re-planned time (plan of the rest, from 6 s)
    rest = Utterance(SPOKEN[SECOND:], "en")
    rest_plan = TimingModel(VirtualClock()).plan(rest)
    onset = {w.offset: w.t for w in rest_plan.words}
    req = _requests(result)
    joy_word = SPOKEN.index("happy") - SECOND
    listener_word = SPOKEN.index("is here") - SECOND
    assert req["anim:right_arm;wave;1"]["t"] == pytest.approx(6.0)
    assert req["facial:joy"]["t"] == pytest.approx(6.0 + onset[joy_word])
    assert req["facial:joy"]["planned_t"] == pytest.approx(req["facial:joy"]["t"])
    assert req["look:listener"]["t"] == pytest.approx(6.0 + onset[listener_word])
    assert not check_trace(result.events, profile)
    assert "reason" not in _ev(result, "done")[0]


def test_resume_when_not_paused_and_pause_twice_are_refused(profile: Profile, tour: Tour) -> None:
    results: list[CommandResult] = []
    result, _ = _run(
        profile,
        tour,
        [(0.2, "resume"), (0.5, "pause"), (0.6, "pause"), (4.0, "resume"), (4.1, "resume")],
        results=results,
    )
    assert [r.code for r in results] == [
        "not_paused",
        "accepted",
        "already_paused",
        "accepted",
        "not_paused",
    ]
    assert len(_ev(result, "pause")) == len(_ev(result, "resume")) == 1
    assert len(_requests(result)) == 3  # every tag still fired once


def test_resume_before_the_sentence_end_withdraws_the_pause(profile: Profile, tour: Tour) -> None:
    plain, _ = _run(profile, tour, [])
    withdrawn, _ = _run(profile, tour, [(0.5, "pause"), (0.7, "resume")])
    assert not _ev(withdrawn, "pause")
    strip = lambda r: [e for e in r.events]  # noqa: E731
    assert strip(withdrawn) == strip(plain)


def test_pause_in_the_last_sentence_waits_before_settling(profile: Profile, tour: Tour) -> None:
    full = _plan(TEXT, profile, tour)
    result, _ = _run(profile, tour, [(full.duration - 0.3, "pause"), (40.0, "resume")])
    (pause,) = _ev(result, "pause")
    assert pause["t"] == pytest.approx(full.duration)
    assert pause["offset"] == len(parse(TEXT, profile, tour).text)
    assert len(_ev(result, "speech_end")) == 1
    (resume,) = _ev(result, "resume")
    assert resume["t"] == pytest.approx(40.0) and resume["offset"] == pause["offset"]
    assert _ev(result, "done")[0]["t"] >= 40.0  # nothing moved on while paused
    assert len(_requests(result)) == 3


def test_while_paused_running_actions_finish_and_defaults_go_on(
    profile: Profile, tour: Tour
) -> None:
    # the wave starts on "This", then the pause cuts speech at the end of sentence 2
    full = _plan(TEXT, profile, tour)
    this = next(w.t for w in full.words if w.offset == SECOND)
    result, _ = _run(profile, tour, [(this + 0.1, "pause"), (60.0, "resume")])
    (pause,) = _ev(result, "pause")
    wave = _requests(result)["anim:right_arm;wave;1"]["action_id"]
    assert any(e["event"] == "complete" and e.get("action_id") == wave for e in result.events)
    assert not any(e["event"] == "cancel" and e.get("action_id") == wave for e in result.events)
    during = [
        e
        for e in result.events
        if e["event"] == "start" and pause["t"] < e["t"] < 60.0 and e.get("source") == "default"
    ]
    assert during, "defaults (eye contact) go on while paused"
    assert not any(
        e["event"] == "request" and e.get("source") == "scenario" and pause["t"] < e["t"] < 60.0
        for e in result.events
    )
    assert not check_trace(result.events, profile)


def test_pause_before_the_first_word_and_preempt_while_paused(profile: Profile, tour: Tour) -> None:
    result, _ = _run(profile, tour, [(0.0, "pause"), (3.0, "preempt")], wait_start=False)
    (pause,) = _ev(result, "pause")
    assert pause["offset"] == 0
    assert not _requests(result)
    assert _ev(result, "done")[0]["reason"] == "preempt"


def test_a_lead_cue_of_the_next_sentence_waits_for_resume(profile: Profile, tour: Tour) -> None:
    result, _ = _run(profile, tour, [(0.5, "pause"), (6.0, "resume")], lead=1.5)
    wave = _requests(result)["anim:right_arm;wave;1"]
    assert wave["t"] >= 6.0 - 1e-9  # not sent early into the pause


def test_the_live_view_sees_whole_text_offsets_after_resume(profile: Profile, tour: Tour) -> None:
    _, speech = _run(profile, tour, [(0.5, "pause"), (6.0, "resume")])
    late = [e for e in speech if e.kind == "word" and e.t >= 6.0]
    assert late and late[0].offset == SECOND
    assert [e.kind for e in speech].count("end") == 2  # the pause ends speech for the view


def test_pause_when_nothing_plays_is_not_applicable(profile: Profile) -> None:
    from mentorguide.trace import Trace

    clock = LoopClock()
    player = Player(
        Dispatcher(profile, SimRobot(profile), clock=clock, trace=Trace()),
        TimingModel(clock),
        clock=clock,
        trace=Trace(),
    )
    assert player.pause().code == "not_applicable"
    assert player.resume().code == "not_applicable"
    assert not player.paused


@pytest.mark.espeak
@pytest.mark.skipif(not espeak_available(), reason="needs libespeak-ng.so.1")
def test_espeak_resynthesises_from_the_resume_offset(profile: Profile, tour: Tour) -> None:
    def espeak(clock: LoopClock) -> EspeakEngine:
        return EspeakEngine(clock, sink="none")

    result, _ = _run(profile, tour, [(0.5, "pause"), (8.0, "resume")], engine=espeak)
    (pause,) = _ev(result, "pause")
    assert pause["offset"] == SECOND
    rest_plan = VirtualClock().run(
        EspeakEngine(LoopClock(), sink="none").prepare(
            parse(TEXT, profile, tour).utterance("en").__class__(SPOKEN[SECOND:], "en")
        )
    )
    onset = {w.offset: w.t for w in rest_plan.words}
    req = _requests(result)
    assert req["anim:right_arm;wave;1"]["t"] == pytest.approx(8.0, abs=1e-6)
    assert req["facial:joy"]["t"] == pytest.approx(
        8.0 + onset[SPOKEN.index("happy") - SECOND], abs=0.02
    )


class _LiveOnly:
    """A speech engine that only speaks (no plan ahead), like a remote speech service."""

    def __init__(self, clock: LoopClock) -> None:
        self.model = TimingModel(clock)

    async def speak(self, utterance: Utterance, listener: Callable[[SpeechEvent], None]) -> None:
        await self.model.speak(utterance, listener)


def test_an_engine_without_a_plan_stops_at_the_next_sentence_word(
    profile: Profile, tour: Tour
) -> None:
    result, _ = _run(profile, tour, [(0.5, "pause"), (9.0, "resume")], engine=_LiveOnly)
    (pause,) = _ev(result, "pause")
    assert pause["offset"] == SECOND
    req = _requests(result)
    assert req["anim:right_arm;wave;1"]["t"] == pytest.approx(9.0)
    assert all(
        e["t"] < pause["t"] + 1e-9 or e["t"] >= 9.0
        for e in _ev(result, "request")
        if e.get("source") == "scenario"
    )
