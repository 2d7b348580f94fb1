"""Zenoh wire messages: every to_*/from_* pair round trip, and bad input is named."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.backends.conversions.zenoh import (
    ActStatus,
    ZenohKeys,
    from_act_status,
    from_cancel,
    from_command,
    from_speech_event,
    from_speech_plan,
    from_speech_request,
    from_trace_event,
    from_utterance,
    robot_id,
    to_act_status,
    to_cancel,
    to_command,
    to_speech_event,
    to_speech_plan,
    to_speech_request,
    to_trace_event,
    to_utterance,
)
from mentorguide.errors import BackendError
from mentorguide.player.speech.plan import SpeechPlan
from mentorguide.protocols import Command, SpeechEvent, SpeechMark, Utterance

_text = st.text(max_size=30)
_num = st.floats(allow_nan=False, allow_infinity=False, width=32)
_vec = st.tuples(_num, _num, _num)

commands = st.builds(
    Command,
    action_id=_text,
    agent=_text,
    kind=st.sampled_from(["pose", "anim", "look", "turn", "point", "facial"]),
    name=st.none() | _text,
    times=st.integers(1, 9),
    target=st.none() | _vec,
    angle_deg=st.none() | _num,
    duration=st.floats(0, 100),
    resources=st.lists(_text, max_size=4).map(tuple),
)
utterances = st.builds(
    Utterance,
    text=_text,
    language=st.sampled_from(["en", "ru"]),
    marks=st.lists(st.builds(SpeechMark, _text, st.integers(0, 99)), max_size=4).map(tuple),
    pauses=st.lists(st.tuples(st.integers(0, 99), st.floats(0, 5)), max_size=3).map(tuple),
)
events = st.builds(
    SpeechEvent,
    kind=st.sampled_from(["start", "mark", "word", "end"]),
    t=st.floats(0, 1000),
    name=st.none() | _text,
    offset=st.none() | st.integers(0, 999),
    length=st.none() | st.integers(0, 99),
)


@settings(max_examples=200, deadline=None)
@given(commands)
def test_command_round_trip(command: Command) -> None:
    assert from_command(to_command(command)) == command


@settings(max_examples=100, deadline=None)
@given(
    st.builds(
        ActStatus,
        _text,
        st.sampled_from(["accepted", "progress", "complete", "cancelled", "failed"]),
        st.floats(0, 1),
        st.none() | _text,
    )
)
def test_act_status_round_trip(status: ActStatus) -> None:
    assert from_act_status(to_act_status(status)) == status


@settings(deadline=None)
@given(_text)
def test_cancel_round_trip(action_id: str) -> None:
    assert from_cancel(to_cancel(action_id)) == action_id


@settings(max_examples=100, deadline=None)
@given(utterances, _text)
def test_utterance_and_speech_request_round_trip(utterance: Utterance, rid: str) -> None:
    assert from_utterance(to_utterance(utterance)) == utterance
    assert from_speech_request(to_speech_request(rid, utterance)) == (rid, utterance)


@settings(max_examples=100, deadline=None)
@given(events)
def test_speech_event_round_trip(event: SpeechEvent) -> None:
    assert from_speech_event(to_speech_event(event)) == event


@settings(max_examples=50, deadline=None)
@given(utterances, st.floats(0, 100), st.lists(events, max_size=5).map(tuple))
def test_speech_plan_round_trip(
    utterance: Utterance, duration: float, evs: tuple[SpeechEvent, ...]
) -> None:
    plan = SpeechPlan(utterance, duration, evs)
    assert from_speech_plan(to_speech_plan(plan)) == plan


def test_trace_event_round_trip() -> None:
    event = {"t": 1.5, "event": "start", "agent": "head", "resources": ["head"], "priority": 2}
    assert from_trace_event(to_trace_event(event)) == event


@pytest.mark.parametrize(
    ("fn", "data", "needle"),
    [
        (from_command, b"not json", "expected JSON"),
        (from_command, b"[1]", "JSON object"),
        (from_command, b'{"v":1,"agent":"head"}', "action_id"),
        (from_command, b'{"v":99,"action_id":"a","agent":"h","kind":"pose"}', "wire version"),
        (from_act_status, b'{"v":1,"status":"exploded"}', "status must be one of"),
        (from_speech_event, b'{"v":1,"kind":"shout"}', "kind must be"),
        (from_cancel, b'{"v":1}', "action_id"),
        (from_trace_event, b'{"t":1}', "trace event"),
    ],
)
def test_bad_messages_are_named(fn: object, data: bytes, needle: str) -> None:
    with pytest.raises(BackendError, match=needle):
        fn(data)  # type: ignore[operator]


def test_keys_and_robot_id() -> None:
    keys = ZenohKeys(robot_id("MENTOR-1"))
    assert keys.act("right_arm") == "mentorguide/mentor_1/act/right_arm"
    assert keys.act_all == "mentorguide/mentor_1/act/*"
    assert {keys.cancel, keys.state, keys.alive, keys.trace, keys.speech_say} == {
        "mentorguide/mentor_1/cancel",
        "mentorguide/mentor_1/state",
        "mentorguide/mentor_1/alive",
        "mentorguide/mentor_1/trace",
        "mentorguide/mentor_1/speech/say",
    }
    assert robot_id("!!!") == "robot"


def test_command_names_its_controller() -> None:
    from mentorguide.backends.conversions.zenoh import command_controller

    command = Command("a", "head", "look", target=(1.0, 2.0, 1.5), duration=0.6)
    data = to_command(command, "zid42")
    assert command_controller(data) == "zid42" and from_command(data) == command
    assert command_controller(to_command(command)) is None


def test_navigate_command_round_trip() -> None:
    from mentorguide.backends.conversions.zenoh import (
        from_command,
        navigate_command,
        navigate_goal,
        to_command,
    )

    cmd = navigate_command("nav1", 1.5, -2.0, 90.0, speed=0.4, turn_rate=45.0, duration=12.5)
    back = from_command(to_command(cmd))
    assert back == cmd and back.kind == "navigate" and back.agent == "base"
    assert navigate_goal(back) == (1.5, -2.0, 90.0, 0.4, 45.0)
    assert navigate_goal(navigate_command("n", 0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0, None, None)
