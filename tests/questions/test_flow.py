"""A question mid-sentence, in virtual time: pause at the sentence end, gaze and thinking in
the same tick, the answer's tags on its words, the narrative resumed at the next sentence
with every later tag on its word; and in real time against the local LLM test server."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from typing import Any

import pytest

from mentorguide.audience import ScriptedPeople, Track
from mentorguide.backends.sim import SimRobot
from mentorguide.clock import TICK, LoopClock, VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.generation.llm import OpenAIChatClient
from mentorguide.language import parse
from mentorguide.operator import OperatorCommand, parse_script_entry
from mentorguide.player.player import Player
from mentorguide.player.speech import open_speech
from mentorguide.profile import Profile
from mentorguide.protocols import ChatClient, PeopleSource
from mentorguide.questions import AnswerContext
from mentorguide.questions.flow import THINKING, QuestionFlow, apply_commands
from mentorguide.tour import Tour
from mentorguide.trace import Trace

TEXT = (
    "<facial:joy> Welcome to our laboratory, where robots are built every day. "
    "<anim:right_arm;wave;1> This gripper is soft, and it is made of silicone rubber. "
    "It can hold an egg <facial:surprise> without breaking it. "
    "<pose:both_arms;open_arms> That is all about the gripper."
)
DESCRIPTION = (
    "The soft gripper is made of silicone rubber. It weighs two hundred grams. "
    "It can hold an egg without breaking it."
)


async def _run(
    profile: Profile,
    tour: Tour,
    script: Sequence[str],
    *,
    people: PeopleSource | None = None,
    client: ChatClient | None = None,
    timeout: float = 4.0,
    text: str = TEXT,
) -> list[dict[str, Any]]:
    clock = LoopClock()
    trace = Trace(clock.now)
    controller = Dispatcher(
        profile, SimRobot(profile), clock=clock, trace=trace, tour=tour, people=people
    )
    player = Player(controller, open_speech("model", clock), clock=clock, trace=trace)

    def context(said: str) -> AnswerContext:
        return AnswerContext(DESCRIPTION, profile, tour, exhibit_id="soft_gripper", narrative=said)

    flow = QuestionFlow(player, context, clock=clock, trace=trace, client=client, timeout=timeout)
    commands: list[OperatorCommand] = [parse_script_entry(s) for s in script]
    driver = asyncio.ensure_future(
        apply_commands(player, commands, flow=flow, clock=clock, trace=trace)
    )
    await player.play(parse(text, profile, tour))
    await driver
    return trace.events


def _virtual(
    profile: Profile, tour: Tour, script: Sequence[str], **kw: Any
) -> list[dict[str, Any]]:
    return VirtualClock().run(_run(profile, tour, script, **kw))


def _one(events: list[dict[str, Any]], kind: str) -> dict[str, Any]:
    (found,) = [e for e in events if e["event"] == kind]
    return found


def _starts(events: list[dict[str, Any]], action: str) -> list[dict[str, Any]]:
    return [e for e in events if e["event"] == "start" and e["action"] == action]


def test_a_question_mid_sentence_pauses_at_its_end_thinks_answers_and_resumes(
    profile: Profile, tour: Tour
) -> None:
    events = _virtual(profile, tour, ["1.0 question 2 How much does it weigh?"])
    text = _one(events, "speech_start")["text"]
    second = text.index("This gripper")
    question, pause = _one(events, "question"), _one(events, "pause")
    answer, resume = _one(events, "answer"), _one(events, "resume")
    assert question["t"] == 1.0 and question["person"] == 2
    # the pause comes at the end of the first sentence: no word of the second before it
    assert pause["offset"] == second and pause["t"] > 1.0
    words = [
        e
        for e in events
        if e["event"] == "speech_mark" and e.get("mark") == "word" and not e.get("interjection")
    ]
    first_sentence = [w for w in words if w["offset"] < second]
    assert max(w["t"] for w in first_sentence) < pause["t"]
    assert all(w["t"] >= resume["t"] for w in words if w["offset"] >= second)
    # gaze to the person in the pause's own tick; an offline answer is made by then, so
    # no thinking gesture (it would be started and cut off in one instant)
    (look,) = [e for e in _starts(events, "look:listener") if e["source"] == "scenario"]
    assert look["person"] == 2 and tuple(look["target"]) == tour.audience[2]
    assert abs(look["t"] - pause["t"]) <= TICK
    for tag in THINKING:
        assert _starts(events, tag) == []
    # the answer: offline, the best sentence, at once; then speech resumes where it paused
    assert answer["source"] == "offline" and answer["text"] == "It weighs two hundred grams."
    assert answer["latency"] == pytest.approx(answer["t"] - question["t"])
    assert answer["t"] == pytest.approx(pause["t"])
    assert resume["offset"] == second and resume["t"] > answer["t"]
    assert check_trace(events, profile) == []


def test_every_later_tag_still_fires_on_its_word_after_the_answer(
    profile: Profile, tour: Tour
) -> None:
    events = _virtual(profile, tour, ["1.0 question How heavy is the gripper?"])
    resume = _one(events, "resume")
    marks = {
        e["mark"]: e["t"]
        for e in events
        if e["event"] == "speech_mark" and str(e.get("mark", "")).startswith("t")
    }
    later = [
        e for e in events if e["event"] == "request" and "planned_t" in e and e["t"] >= resume["t"]
    ]
    assert {e["action"] for e in later} >= {
        "anim:right_arm;wave;1",
        "facial:surprise",
        "pose:both_arms;open_arms",
    }
    scenario = parse(TEXT, profile, tour)
    by_offset = {t.offset: f"t{t.index}" for t in scenario.tags}
    for e in later:
        mark = by_offset.get(e["offset"])
        if mark is not None and mark in marks:  # (the answer's own tags have no main mark)
            assert e["t"] == pytest.approx(marks[mark]) == pytest.approx(e["planned_t"])
    # without the question the same tags fire on the same words, shifted in time only
    plain = VirtualClock().run(_run(profile, tour, []))

    def offsets(evs: list[dict[str, Any]]) -> list[tuple[int, str]]:
        return sorted(
            (e["offset"], e["action"])
            for e in evs
            if e["event"] == "request"
            and e.get("offset") is not None
            and e.get("source") == "scenario"
            and e["offset"] >= resume["offset"] - 1
            and e["t"] >= 2.0
        )

    answer_tags = {(0, "facial:interest")}
    assert [o for o in offsets(later) if o not in answer_tags] == [
        o for o in offsets(plain) if o not in answer_tags
    ]


def test_a_tracked_person_who_asks_keeps_the_gaze(profile: Profile, tour: Tour) -> None:
    anna = Track("anna", True, ((0.0, 2.0, 1.0, 1.6), (60.0, 2.0, 1.0, 1.6)))
    boris = Track("boris", True, ((0.0, 2.0, -1.0, 1.6), (60.0, 2.0, -1.0, 1.6)))
    events = _virtual(
        profile,
        tour,
        ["1.0 question #anna What is it made of?"],
        people=ScriptedPeople([anna, boris]),
    )
    pause = _one(events, "pause")
    (look,) = [e for e in _starts(events, "look:listener") if e["t"] == pause["t"]]
    assert look["person"] == "anna" and look["target"] == [2.0, 1.0, 1.6]
    assert _one(events, "answer")["text"] == "The soft gripper is made of silicone rubber."


def test_a_question_while_the_operator_paused_is_answered_and_speech_stays_paused(
    profile: Profile, tour: Tour
) -> None:
    events = _virtual(
        profile, tour, ["1.0 pause", "6.0 question Can it hold an egg?", "12.0 resume"]
    )
    answer, resume = _one(events, "answer"), _one(events, "resume")
    assert answer["t"] == pytest.approx(6.0)
    assert resume["t"] >= 12.0  # the answer did not resume speech: the operator did
    assert check_trace(events, profile) == []


def test_a_question_in_the_last_sentence_is_answered_before_the_end(
    profile: Profile, tour: Tour
) -> None:
    events = _virtual(
        profile, tour, ["1.0 question Can it hold an egg?"], text="Hello there, friends."
    )
    kinds = [
        e["event"] for e in events if e["event"] in ("question", "answer", "speech_end", "done")
    ]
    assert kinds == ["question", "speech_end", "answer", "done"]
    assert check_trace(events, profile) == []


@pytest.mark.parametrize("delay, expected", [(0.0, "llm"), (2.0, "offline")])
async def test_a_question_answered_by_the_llm_or_offline_past_its_timeout_in_real_time(
    profile: Profile, tour: Tour, delay: float, expected: str
) -> None:
    reply = "<facial:joy> It weighs two hundred grams, <anim:head;nodding;1> light as a bird."
    script = [
        FakeReply(hang=delay, body=FakeReply.answer(reply).body)
        if delay
        else FakeReply.answer(reply)
    ]
    text = "Welcome to the lab. <facial:joy> This is our gripper."
    with FakeChatServer(script) as server:
        async with OpenAIChatClient(server.base_url, "m", max_retries=0, timeout=10) as client:
            events = await _run(
                profile,
                tour,
                ["0.2 question How heavy is it?"],
                client=client,
                timeout=0.5,
                text=text,
            )
        prompt = server.requests[0].text
    assert "Welcome to the lab." in prompt  # what was said so far (to the sentence end)
    assert "This is our gripper" not in prompt
    answer = _one(events, "answer")
    assert answer["source"] == expected
    if expected == "llm":
        assert answer["text"] == "It weighs two hundred grams, light as a bird."
        assert [e for e in _starts(events, "anim:head;nodding;1") if e["source"] == "scenario"]
    else:
        assert "0.5 s" in answer["note"]
    question = _one(events, "question")
    assert answer["latency"] < (_one(events, "pause")["t"] - question["t"]) + 0.5 + 0.3
    assert check_trace(events, profile) == []


def test_the_answer_event_is_traced_once_per_question(profile: Profile, tour: Tour) -> None:
    events = _virtual(profile, tour, ["1.0 question How heavy?", "1.1 question Egg?"])
    assert [e["event"] for e in events].count("answer") == 2
    assert check_trace(events, profile) == []


def test_a_preemption_while_answering_stops_the_answer_too(profile: Profile, tour: Tour) -> None:
    events = _virtual(profile, tour, ["1.0 question Is it made of silicone?", "6.0 stop"])
    answer = _one(events, "answer")
    assert answer["t"] < 6.0
    assert [e for e in events if e["event"] == "resume"] == []
    assert events[-1]["event"] == "done" and events[-1]["reason"] == "preempt"
    assert not [e for e in events if e["event"] == "request" and e["t"] > 6.0 and e.get("offset")]
    assert check_trace(events, profile) == []


async def test_interject_is_refused_unless_speech_is_paused(profile: Profile, tour: Tour) -> None:
    clock = LoopClock()
    trace = Trace(clock.now)
    controller = Dispatcher(profile, SimRobot(profile), clock=clock, trace=trace, tour=tour)
    player = Player(controller, open_speech("model", clock), clock=clock, trace=trace)
    with pytest.raises(RuntimeError, match="not paused"):
        await player.interject(parse("Hello.", profile, tour))
    assert not player.can_pause and player.spoken_text() == ""


class _SlowLLM:
    """A chat client that answers after ``seconds`` of the run's clock (virtual time)."""

    def __init__(self, clock: LoopClock, seconds: float) -> None:
        self.clock, self.seconds = clock, seconds

    async def complete(self, messages: Sequence[Any], *, temperature: float = 0.0) -> str:
        await self.clock.sleep(self.seconds)
        return "<facial:joy> It weighs two hundred grams."


def _no_twitch(events: list[dict[str, Any]]) -> None:
    """No background action is started and ended (cancelled) in one instant."""
    started = {e["action_id"]: e["t"] for e in events if e["event"] == "start"}
    for e in events:
        if e["event"] == "cancel" and e.get("source") == "background":
            assert e["t"] - started.get(e["action_id"], -1.0) > TICK, e


@pytest.mark.parametrize("after_pause", [None, -0.5, 0.1, 2.0])
def test_the_thinking_gesture_shows_only_while_an_answer_is_awaited_and_is_seen(
    profile: Profile, tour: Tour, after_pause: float | None
) -> None:
    """Session 3: an offline answer started and cancelled the gesture at one t. Offline
    (None), an LLM answer made before the pause, just after it and well after it."""
    from mentorguide.questions.flow import THINKING_MIN_SECONDS

    offline = _virtual(profile, tour, ["1.0 question How heavy?"])
    t_pause = _one(offline, "pause")["t"]

    async def run(seconds: float) -> list[dict[str, Any]]:
        client = _SlowLLM(LoopClock(), seconds)
        return await _run(profile, tour, ["1.0 question How heavy?"], client=client, timeout=20)

    events = offline
    if after_pause is not None:
        events = VirtualClock().run(run(t_pause - 1.0 + after_pause))
    _no_twitch(events)
    pause, answer = _one(events, "pause"), _one(events, "answer")
    assert pause["t"] == pytest.approx(t_pause)
    thinking = [s for tag in THINKING for s in _starts(events, tag)]
    if after_pause is None or after_pause < 0:  # made by the pause: spoken, no gesture
        assert thinking == [] and answer["t"] == pytest.approx(pause["t"])
    else:
        assert answer["source"] == "llm"
        assert len(thinking) == 2 and all(s["t"] == pytest.approx(pause["t"]) for s in thinking)
        ready = pause["t"] + after_pause
        spoken = max(ready, pause["t"] + THINKING_MIN_SECONDS)
        assert answer["t"] == pytest.approx(spoken, abs=TICK)
        arm = next(s for s in thinking if s["action"].startswith("pose:"))
        ended = [e for e in events if e.get("action_id") == arm["action_id"]]
        assert ended[-1]["event"] in ("cancel", "complete")
        assert ended[-1]["t"] >= arm["t"] + THINKING_MIN_SECONDS - TICK
    assert check_trace(events, profile) == []


def _answer_words(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [
        e
        for e in events
        if e["event"] == "speech_mark" and e.get("mark") == "word" and e.get("interjection")
    ]


def test_the_answers_words_are_recorded_like_narration(profile: Profile, tour: Tour) -> None:
    """Session 3: the answer's words were not in the trace (only its text on ``answer``)."""
    events = _virtual(profile, tour, ["1.0 question How much does it weigh?"])
    answer, resume = _one(events, "answer"), _one(events, "resume")
    words = _answer_words(events)
    assert [w["text"] for w in words] == ["It", "weighs", "two", "hundred", "grams"]
    assert words[0]["t"] == answer["t"] and events.index(answer) < events.index(words[0])
    assert all(answer["t"] <= w["t"] < resume["t"] for w in words)
    assert [w["t"] for w in words] == sorted(w["t"] for w in words)
    # the narrative's own words are those of a run without the question, shifted in time
    plain = _virtual(profile, tour, [])
    narrative = [
        (e["offset"], e["text"])
        for e in events
        if e["event"] == "speech_mark" and e.get("mark") == "word" and not e.get("interjection")
    ]
    assert narrative == [
        (e["offset"], e["text"])
        for e in plain
        if e["event"] == "speech_mark" and e.get("mark") == "word"
    ]
    assert check_trace(events, profile) == []


def test_metrics_export_and_console_read_the_answers_speech(profile: Profile, tour: Tour) -> None:
    from mentorguide.console import state_at
    from mentorguide.experiment.lifecycle import speech_intervals
    from mentorguide.experiment.metrics import compute_metrics
    from mentorguide.export.model import build_recording

    async def run() -> list[dict[str, Any]]:  # an LLM that takes 2 s past the pause
        offline = await _run(profile, tour, ["1.0 question How heavy?"])
        t_pause = _one(offline, "pause")["t"]
        client = _SlowLLM(LoopClock(), t_pause - 1.0 + 2.0)
        return await _run(profile, tour, ["1.0 question How heavy?"], client=client, timeout=20)

    events = VirtualClock().run(run())
    pause, answer, resume = _one(events, "pause"), _one(events, "answer"), _one(events, "resume")
    # the wait for the answer is a recorded silence (written when it ends, begun at the pause)
    silence = next(
        e for e in events if e["event"] == "speech_mark" and e.get("since") == pause["t"]
    )
    assert silence["t"] == answer["t"] and silence["pause"] == pytest.approx(2.0, abs=TICK)
    spans = speech_intervals(events)
    assert not any(a < pause["t"] + 1.0 < b for a, b in spans)  # silent while thinking
    assert any(a <= answer["t"] + 0.1 < b for a, b in spans)  # speaking the answer
    m = compute_metrics(events, profile)
    assert m.silent_animation_s >= 2.0 - TICK  # the thinking gesture moves in that silence
    words = [w.text for w in build_recording(events).words]
    assert words[words.index("It") : words.index("It") + 5] == [
        "It",
        "weighs",
        "two",
        "hundred",
        "grams",
    ]
    for w in _answer_words(events):
        shown = state_at(events, w["t"])["sentence"]
        assert shown["word"] == w["text"] and shown["text"] == answer["text"]
    after = state_at(events, resume["t"] + 0.01)["sentence"]
    assert after["text"] != answer["text"]


def test_an_operator_pause_is_a_recorded_silence(profile: Profile, tour: Tour) -> None:
    """The metrics took a paused narrative for speech (nothing recorded its silence)."""
    from mentorguide.experiment.lifecycle import speech_intervals

    events = _virtual(profile, tour, ["1.0 pause", "6.0 resume"])
    pause, resume = _one(events, "pause"), _one(events, "resume")
    silence = next(
        e for e in events if e["event"] == "speech_mark" and e.get("since") == pause["t"]
    )
    assert silence["t"] == resume["t"]
    assert silence["pause"] == pytest.approx(resume["t"] - pause["t"])
    assert not any(a < (pause["t"] + resume["t"]) / 2 < b for a, b in speech_intervals(events))
    assert check_trace(events, profile) == []
