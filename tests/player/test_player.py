"""The player on the simulated robot: cues on time, activation, settle/stop, preempt."""

from __future__ import annotations

import asyncio
import random
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.errors import SpeechError
from mentorguide.language import Scenario, parse
from mentorguide.player import Player, PlayResult
from mentorguide.player.speech import TimingModel
from mentorguide.profile import Profile, load_profile
from mentorguide.protocols import SpeechEvent
from mentorguide.tour import Corpus, Tour, bundled_corpus_path, load_corpus
from mentorguide.trace import Trace

TEXT = (
    "<facial:joy> <anim:right_arm;wave;1> Hello and welcome! <look:listener> I am MENTOR-1. "
    "<pause:0.6> <exh:mentor1_robot> This is my spare head. <anim:head;nodding;2> Yes, really. "
    "<pose:both_arms;open_arms> Shall we go on?"
)


def _play(
    scenario: Scenario,
    profile: Profile,
    tour: Tour,
    *,
    lead: float = 0.0,
    language: str = "en",
    preempt_at: float | None = None,
) -> tuple[PlayResult, SimRobot, list[SpeechEvent]]:
    clock = VirtualClock()
    speech: list[SpeechEvent] = []

    async def main() -> tuple[PlayResult, SimRobot]:
        loop_clock = LoopClock()
        trace = Trace(loop_clock.now)
        robot = SimRobot(profile)
        dispatcher = Dispatcher(profile, robot, clock=loop_clock, trace=trace, tour=tour, seed=1)
        player = Player(
            dispatcher,
            TimingModel(loop_clock),
            clock=loop_clock,
            trace=trace,
            lead=lead,
            on_speech=speech.append,
        )
        if preempt_at is None:
            return await player.play(scenario, language=language), robot
        task = asyncio.create_task(player.play(scenario, language=language))
        await asyncio.sleep(preempt_at)
        await player.preempt()
        return await task, robot

    result, robot = clock.run(main())
    return result, robot, speech


def _events(result: PlayResult, kind: str) -> list[dict[str, Any]]:
    return [e for e in result.trace.events if e["event"] == kind]


@pytest.fixture(scope="module")
def scenario(profile: Profile, corpus: Corpus) -> Scenario:
    s = parse(TEXT, profile, corpus.tour)
    assert not s.has_errors
    return s


def test_every_request_happens_at_its_planned_time(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    result, _, _ = _play(scenario, profile, corpus.tour)
    plan = TimingModel(LoopClock()).plan(scenario.utterance("en"))
    times = plan.mark_times()
    requests = [
        e for e in _events(result, "request") if e.get("source") == "scenario" and "offset" in e
    ]
    non_pause = [t for t in scenario.tags if t.action.type != "pause"]
    assert [r["offset"] for r in requests] == [t.offset for t in non_pause]
    start = _events(result, "speech_start")[0]["t"]
    for request, tag in zip(requests, non_pause, strict=True):
        assert request["t"] == request["planned_t"]
        assert request["planned_t"] == pytest.approx(start + times[f"t{tag.index}"], abs=1e-6)
        assert request["action"] == tag.action.render()[1:-1]


def test_pause_tags_are_speech_not_requests(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    result, _, _ = _play(scenario, profile, corpus.tour)
    assert not any("pause" in str(e.get("action", "")) for e in _events(result, "request"))
    assert result.cues == sum(1 for t in scenario.tags if t.action.type != "pause")


def test_run_order_activation_settle_stop_done(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    result, robot, speech = _play(scenario, profile, corpus.tour)
    kinds = [e["event"] for e in result.trace.events]
    assert kinds[0] == "speech_start" and kinds[-1] == "done"
    t_start = result.trace.events[0]["t"]
    # nothing starts before speech does (agents are stopped until then)
    assert all(e["t"] >= t_start for e in _events(result, "start"))
    end = _events(result, "speech_end")[0]["t"]
    stops = [e for e in _events(result, "start") if e.get("source") == "stop"]
    assert stops and all(e["t"] >= end for e in stops)
    # after done nothing runs: every started action has ended
    ended = {
        e["action_id"] for e in result.trace.events if e["event"] in ("complete", "cancel", "fail")
    }
    assert {e["action_id"] for e in _events(result, "start")} <= ended
    assert set(robot.state.poses.values()) == {"neutral"}
    assert result.duration == pytest.approx(_events(result, "done")[0]["t"] - t_start)
    assert result.speech_duration == pytest.approx(end - t_start)
    assert speech[0].kind == "start" and speech[-1].kind == "end"
    assert check_trace(result.trace.events, profile) == []


def test_lead_sends_long_actions_early(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    result, _, _ = _play(scenario, profile, corpus.tour, lead=0.5)
    start = _events(result, "speech_start")[0]["t"]
    for r in _events(result, "request"):
        if r.get("source") != "scenario" or "offset" not in r:
            continue
        kind = r["action"].split(":")[0]
        lateness = r["t"] - r["planned_t"]
        if kind in ("anim", "exh") and r["planned_t"] - start >= 0.5:
            assert lateness == pytest.approx(-0.5, abs=1e-6)
        elif kind not in ("anim", "exh"):
            assert lateness == pytest.approx(0.0, abs=1e-6)
    assert check_trace(result.trace.events, profile) == []


def test_every_corpus_scenario_plays_to_done_with_invariants(
    corpus: Corpus, profile: Profile
) -> None:
    for entry in corpus.exhibits:
        assert entry.scenario is not None
        scenario = parse(entry.scenario, profile, corpus.tour)
        result, robot, _ = _play(scenario, profile, corpus.tour, language=entry.exhibit.language)
        assert result.trace.events[-1]["event"] == "done", entry.id
        assert not result.preempted
        assert check_trace(result.trace.events, profile) == [], entry.id
        assert set(robot.state.poses.values()) == {"neutral"}, entry.id


def _assert_preempted_cleanly(
    result: PlayResult, robot: SimRobot, speech: list[SpeechEvent], at: float, profile: Profile
) -> None:
    assert result.preempted
    events = result.trace.events
    assert events[-1]["event"] == "done" and events[-1].get("reason") == "preempt"
    # nothing executing afterwards: every start has its end, and the robot is idle
    started = {e["action_id"] for e in events if e["event"] == "start"}
    ended = {e["action_id"] for e in events if e["event"] in ("complete", "cancel", "fail")}
    assert started <= ended
    assert not robot.state.animating
    # limbs neutral
    assert set(robot.state.poses.values()) == {"neutral"}
    # speech stopped: no speech event after the preemption moment, and no end
    assert all(e.t <= at + 1e-9 for e in speech)
    assert not any(e["event"] == "speech_end" for e in events) or at >= result.speech_duration
    # scenario actions running at that moment were cancelled by the preemption, then
    # within one clock tick: every action cut short was cut at the preemption moment
    late = [
        e
        for e in events
        if e["event"] == "cancel" and e.get("source") != "stop" and e["t"] > at + 1e-6
    ]
    assert late == []
    assert not any(
        e["event"] == "start" and e.get("source") != "stop" and e["t"] > at + 1e-6 for e in events
    )
    assert check_trace(events, profile) == []


_PROFILE = load_profile("mentor1")
_SHARED = Path(__file__).resolve().parents[3] / "shared" / "corpus"
_TOUR = load_corpus(_SHARED if (_SHARED / "tour.toml").is_file() else bundled_corpus_path()).tour
_SCENARIO = parse(TEXT, _PROFILE, _TOUR)
_DURATION = _play(_SCENARIO, _PROFILE, _TOUR)[0].duration


@settings(max_examples=12, deadline=None)
@given(fraction=st.floats(min_value=0.0, max_value=0.98))
def test_preempt_at_a_random_moment(fraction: float) -> None:
    at = 0.01 + fraction * _DURATION
    result, robot, speech = _play(_SCENARIO, _PROFILE, _TOUR, preempt_at=at)
    _assert_preempted_cleanly(result, robot, speech, at, _PROFILE)


def test_preempt_on_a_corpus_scenario(profile: Profile, corpus: Corpus) -> None:
    rng = random.Random(7)
    entry = corpus.get("mentor1_robot")
    assert entry.scenario is not None
    scenario = parse(entry.scenario, profile, corpus.tour)
    for at in (rng.uniform(1, 80) for _ in range(3)):
        result, robot, speech = _play(scenario, profile, corpus.tour, preempt_at=at)
        _assert_preempted_cleanly(result, robot, speech, at, profile)


def test_preempt_when_idle_is_a_no_op(profile: Profile, corpus: Corpus) -> None:
    clock = VirtualClock()

    async def main() -> None:
        c = LoopClock()
        trace = Trace(c.now)
        player = Player(
            Dispatcher(profile, SimRobot(profile), clock=c, trace=trace, tour=corpus.tour),
            TimingModel(c),
            clock=c,
            trace=trace,
        )
        await player.preempt()
        assert not player.playing and len(trace) == 0

    clock.run(main())


def test_negative_lead_is_refused(profile: Profile) -> None:
    c = LoopClock()
    trace = Trace(c.now)
    with pytest.raises(ValueError, match="lead"):
        Player(
            Dispatcher(profile, SimRobot(profile), clock=c, trace=trace),
            TimingModel(c),
            clock=c,
            trace=trace,
            lead=-1,
        )


class _NoPlanSpeech:
    """A speech engine that reports marks but cannot plan ahead (like a remote one)."""

    def __init__(self, clock: LoopClock) -> None:
        self.model = TimingModel(clock)

    async def speak(self, utterance: Any, listener: Any) -> None:
        await self.model.speak(utterance, listener)


def test_marks_drive_cues_without_a_plan(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    clock = VirtualClock()

    async def main() -> PlayResult:
        c = LoopClock()
        trace = Trace(c.now)
        d = Dispatcher(profile, SimRobot(profile), clock=c, trace=trace, tour=corpus.tour)
        return await Player(d, _NoPlanSpeech(c), clock=c, trace=trace, lead=1.0).play(scenario)

    result = clock.run(main())
    requests = [e for e in _events(result, "request") if "offset" in e]
    assert len(requests) == result.cues > 0
    assert all(r["t"] == r["planned_t"] for r in requests)  # no plan → no early sending


class _FailingSpeech:
    """Speaks for a second, then fails (a speech backend that dies mid-sentence)."""

    def __init__(self, clock: LoopClock) -> None:
        self.clock = clock

    async def speak(self, utterance: Any, listener: Any) -> None:
        listener(SpeechEvent("start", self.clock.now()))
        await self.clock.sleep(1.0)
        raise SpeechError("speech node vanished")


def test_a_speech_failure_surfaces_and_leaves_the_robot_safe(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    clock = VirtualClock()
    robot = SimRobot(profile)
    trace_box: list[Trace] = []

    async def main() -> None:
        c = LoopClock()
        trace = Trace(c.now)
        trace_box.append(trace)
        d = Dispatcher(profile, robot, clock=c, trace=trace, tour=corpus.tour)
        await Player(d, _FailingSpeech(c), clock=c, trace=trace).play(scenario)

    with pytest.raises(SpeechError, match="vanished"):
        clock.run(main())
    events = trace_box[0].events
    assert events[-1]["event"] == "done" and events[-1]["reason"] == "error"
    assert set(robot.state.poses.values()) == {"neutral"}


class _NeverSettles:
    def __init__(self) -> None:
        self.stopped = False

    def activate(self) -> None:
        return None

    def request(self, action: Any, **_: Any) -> str:
        return "a1"

    async def settle(self) -> None:
        await asyncio.Event().wait()

    async def stop(self) -> None:
        self.stopped = True

    async def preempt(self) -> None:
        return None


def test_settle_is_bounded_and_stop_still_runs(scenario: Scenario) -> None:
    clock = VirtualClock()
    controller = _NeverSettles()

    async def main() -> PlayResult:
        c = LoopClock()
        trace = Trace(c.now)
        player = Player(controller, TimingModel(c), clock=c, trace=trace, settle_timeout=5.0)
        return await player.play(scenario)

    result = clock.run(main())
    assert controller.stopped and not result.preempted
    done = result.trace.events[-1]
    assert done["reason"] == "settle_timeout"
    assert done["t"] == pytest.approx(result.speech_duration + 5.0)


# ---------------------------------------------------------------------- the speech record


def _flat(pairs: Any) -> list[float]:
    return [x for pair in pairs for x in pair]


def _marks(result: PlayResult, mark: str) -> list[dict[str, Any]]:
    return [e for e in _events(result, "speech_mark") if e.get("mark") == mark]


def test_the_trace_records_the_plans_pauses_and_words(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    result, _, _ = _play(scenario, profile, corpus.tour)
    plan = TimingModel(VirtualClock()).plan(scenario.utterance("en"))
    assert plan.pauses  # "," "." and "<pause:0.6>"
    t0 = _events(result, "speech_start")[0]["t"]
    pauses = [(round(e["t"] - t0, 6), e["pause"]) for e in _marks(result, "pause")]
    assert _flat(pauses) == pytest.approx(_flat(plan.pauses))
    assert any(length == pytest.approx(0.6 + 0.4) for _, length in pauses)  # ". <pause:0.6>"
    words = _marks(result, "word")
    assert [(w["offset"], w["length"]) for w in words] == [(w.offset, w.length) for w in plan.words]
    assert [w["t"] - t0 for w in words] == pytest.approx([w.t for w in plan.words])
    assert [w["text"] for w in words][:3] == ["Hello", "and", "welcome"]
    tags = [e for e in _events(result, "speech_mark") if e.get("mark") not in ("pause", "word")]
    assert len(tags) == result.cues and all(e["mark"].startswith("t") for e in tags)
    times = [e["t"] for e in result.trace.events]
    assert times == sorted(times)  # recorded live, in time order
    assert check_trace(result.trace.events, profile) == []


def test_words_are_optional_pauses_are_not(scenario: Scenario, profile: Profile) -> None:
    clock = VirtualClock()

    async def main() -> PlayResult:
        c = LoopClock()
        trace = Trace(c.now)
        d = Dispatcher(profile, SimRobot(profile), clock=c, trace=trace)
        engine = TimingModel(c, words=False)
        return await Player(d, engine, clock=c, trace=trace, words=False).play(scenario)

    result = clock.run(main())
    assert _marks(result, "word") == []
    assert len(_marks(result, "pause")) == len(
        TimingModel(VirtualClock()).plan(scenario.utterance("en")).pauses or ()
    )


def test_a_preempted_run_records_only_the_pauses_before_it(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    result, _, _ = _play(scenario, profile, corpus.tour, preempt_at=3.0)
    t0 = _events(result, "speech_start")[0]["t"]
    assert result.preempted
    assert all(e["t"] <= t0 + 3.0 for e in _marks(result, "pause") + _marks(result, "word"))
    assert _marks(result, "word")


def test_without_a_plan_live_words_and_their_gaps_are_recorded(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    clock = VirtualClock()

    async def main() -> PlayResult:
        c = LoopClock()
        trace = Trace(c.now)
        d = Dispatcher(profile, SimRobot(profile), clock=c, trace=trace, tour=corpus.tour)
        return await Player(d, _NoPlanSpeech(c), clock=c, trace=trace).play(scenario)

    result = clock.run(main())
    plan = TimingModel(VirtualClock()).plan(scenario.utterance("en"))
    assert len(_marks(result, "word")) == len(plan.words)
    t0 = _events(result, "speech_start")[0]["t"]
    pauses = _marks(result, "pause")
    live = [(round(e["since"] - t0, 6), e["pause"]) for e in pauses]
    # written once known (the next word), saying when it began: the trace never goes back
    assert all(e["t"] >= e["since"] + e["pause"] - 1e-6 for e in pauses)
    # the timing model's own words: the estimate finds exactly the planned pauses (the
    # comma pauses of 0.2 s included, they are above the 0.15 s threshold)
    assert _flat(live) == pytest.approx(_flat(plan.pauses or ()))


def test_after_speech_the_stop_waits_until_only_defaults_and_background_run(
    profile: Profile, corpus: Corpus
) -> None:
    """SPEC §5: after speech ends the dispatcher waits until every agent is idle, in
    default or in background, and only then stops (no scenario action is cut by it)."""
    late = parse(
        "Hello and welcome. <anim:right_arm;count_on_fingers;2> Bye!", profile, corpus.tour
    )
    result, _, _ = _play(late, profile, corpus.tour)  # the gesture (6 s) outlives speech
    events = result.trace.events
    stop_t = min(e["t"] for e in events if e["event"] == "request" and e["source"] == "stop")
    scenario_ends = [
        e
        for e in events
        if e["event"] in ("complete", "cancel", "fail") and e["source"] == "scenario"
    ]
    assert scenario_ends and all(e["t"] <= stop_t for e in scenario_ends)
    assert not [e for e in scenario_ends if e.get("by") == "stop"]
    end = _events(result, "speech_end")[0]["t"]
    assert any(e["t"] > end for e in scenario_ends)  # the wait was real: it outlived speech


def test_preempt_cancels_every_action_naming_preempt(
    scenario: Scenario, profile: Profile, corpus: Corpus
) -> None:
    """SPEC §5/§7: a preempted scenario cancels what runs with ``by: "preempt"``."""
    result, _, _ = _play(scenario, profile, corpus.tour, preempt_at=1.0)
    cancels = [e for e in _events(result, "cancel") if e["source"] != "stop"]
    assert cancels and {e["by"] for e in cancels} == {"preempt"}
    assert all(e["t"] == pytest.approx(1.0) for e in cancels)
    assert any(e["action"] == "anim:right_arm;wave;1" for e in cancels)
