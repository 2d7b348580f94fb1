"""state_at: what the console shows at time t, from the trace alone."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.console.state import Room, TraceIndex, reason_in_words, state_at
from mentorguide.player.session import default_tour
from mentorguide.trace import TraceEvent

ROOM = Room.from_tour(default_tour())


def _running_from_trace(events: list[TraceEvent], t: float) -> dict[str, str]:
    """An independent reading: per agent, the action started at or before t, not ended by t."""
    live: dict[str, tuple[str, str]] = {}
    for e in events:
        if "t" not in e:  # the header
            continue
        if e["t"] > t:
            break
        if e["event"] == "start":
            live[e["action_id"]] = (e["agent"], e["action"])
        elif e["event"] in ("complete", "cancel", "fail"):
            live.pop(e["action_id"], None)
    return {agent: action for agent, action in live.values()}


def test_agents_at_t_are_the_actions_running_at_t(played: list[TraceEvent]) -> None:
    index = TraceIndex(played)
    for t in (0.1, 5.0, 15.5, 16.0, 30.0, 45.7, 61.2, 80.0):
        state = state_at(index, t, ROOM)
        got = {agent: a["action"] for agent, a in state["agents"].items()}
        assert got == _running_from_trace(played, t), t


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=0.0, max_value=100.0))
def test_state_is_pure_json_and_progress_is_a_fraction(played: list[TraceEvent], t: float) -> None:
    index = TraceIndex(played)
    a = state_at(index, t, ROOM)
    b = state_at(list(played), t, ROOM)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)  # same from a list
    for agent in a["agents"].values():
        assert 0.0 <= agent["progress"] <= 1.0
    lanes = a["lanes"]
    assert lanes["to"] - lanes["from"] <= 20.0 + 1e-9
    for bars in lanes["rows"].values():
        for bar in bars:
            assert bar["start"] <= t and (bar["end"] is None or bar["end"] >= lanes["from"])


def test_the_sentence_holds_the_word_last_spoken(played: list[TraceEvent]) -> None:
    words = [e for e in played if e["event"] == "speech_mark" and e.get("mark") == "word"]
    w = words[40]
    state = state_at(played, w["t"], ROOM)
    assert state["sentence"]["word"] == w["text"]
    assert state["sentence"]["offset"] == w["offset"]
    assert w["text"] in state["sentence"]["text"]
    assert state["speaking"]


def test_a_right_arm_animation_moves_the_right_arm_only(played: list[TraceEvent]) -> None:
    start = next(
        e for e in played if e["event"] == "start" and e["action"].startswith("anim:right_arm")
    )
    before = state_at(played, start["t"] - 1e-6, ROOM)["body"]
    during = state_at(played, start["t"] + 0.5 * start["duration"], ROOM)["body"]
    assert before["right_arm"]["anim"] is None
    assert during["right_arm"]["anim"] == start["action"].split(";")[1]
    assert 0.4 < during["right_arm"]["phase"] < 0.6


def test_a_turn_is_interpolated_and_then_held(played: list[TraceEvent]) -> None:
    turn = next(
        e
        for e in played
        if e["event"] == "start" and e["action"].startswith("turn:") and e["duration"] > 0.3
    )
    end = next(
        e for e in played if e.get("action_id") == turn["action_id"] and e["event"] == "complete"
    )
    mid = state_at(played, turn["t"] + turn["duration"] / 2, ROOM)["body"]["heading"]
    after = state_at(played, end["t"] + 0.01, ROOM)["body"]["heading"]
    before = state_at(played, turn["t"] - 0.01, ROOM)["body"]["heading"]
    assert min(before, after) - 1e-6 <= mid <= max(before, after) + 1e-6
    assert before != after


def test_the_log_says_why_in_words() -> None:
    events: list[TraceEvent] = [
        {
            "t": 0.0,
            "event": "start",
            "agent": "right_arm",
            "action_id": "a1",
            "action": "anim:right_arm;wave;1",
            "resources": ["right_arm"],
            "source": "scenario",
            "duration": 2.0,
        },
        {
            "t": 0.5,
            "event": "ignore",
            "agent": "right_arm",
            "action_id": "a2",
            "action": "pose:right_arm;raised",
            "reason": "a1",
            "rule": "higher_priority_holds",
        },
        {
            "t": 0.6,
            "event": "delay",
            "agent": "right_arm",
            "action_id": "a3",
            "action": "anim:right_arm;beckon;1",
            "waits_for": "a1",
        },
        {
            "t": 1.0,
            "event": "cancel",
            "agent": "right_arm",
            "action_id": "a1",
            "action": "anim:right_arm;wave;1",
            "by": "preempt",
        },
        {
            "t": 1.1,
            "event": "fail",
            "agent": "head",
            "action_id": "a4",
            "action": "look:listener",
            "reason": "actuator timeout after 2.2 s",
        },
    ]
    log = state_at(events, 2.0)["log"]
    texts = [x["text"] for x in log]
    assert texts == [
        "pose:right_arm;raised ignored: anim:right_arm;wave;1 (a1) of higher priority holds right_arm",
        "anim:right_arm;beckon;1 delayed: waits for anim:right_arm;wave;1 (a1), nearly done",
        "anim:right_arm;wave;1 cancelled: preempted",
        "look:listener failed: actuator timeout after 2.2 s",
    ]
    assert state_at(events, 0.55)["log"][0]["event"] == "ignore"  # nothing after t
    assert len(state_at(events, 0.55)["log"]) == 1
    assert reason_in_words({"event": "operator", "command": "pause", "source": "console"}) == (
        "operator pause from console"
    )


def test_pause_and_tour_progress_come_from_tour_events() -> None:
    events: list[TraceEvent] = [
        {"t": 0.0, "event": "exhibit_start", "exhibit": "mentor1_robot"},
        {"t": 1.0, "event": "operator", "command": "pause", "source": "console"},
        {"t": 1.5, "event": "pause"},
        {"t": 3.0, "event": "resume"},
        {"t": 4.0, "event": "exhibit_done", "exhibit": "mentor1_robot", "outcome": "presented"},
        {"t": 4.1, "event": "exhibit_start", "exhibit": "soft_gripper"},
    ]
    assert state_at(events, 2.0, ROOM)["paused"]
    assert not state_at(events, 3.5, ROOM)["paused"]
    tour = state_at(events, 5.0, ROOM)["tour"]
    assert tour["current"] == "soft_gripper"
    assert tour["exhibits"][0] == {
        "id": "mentor1_robot",
        "title": "MENTOR-1, the robot guide",
        "outcome": "presented",
    }
    assert tour["exhibits"][1]["outcome"] == "current"


def test_recorded_targets_win_over_what_the_tag_names() -> None:
    events: list[TraceEvent] = [
        {
            "t": 0.0,
            "event": "start",
            "agent": "head",
            "action_id": "a1",
            "action": "look:listener",
            "resources": ["head"],
            "source": "default",
            "duration": 0.5,
            "target": [2.2, -0.9, 1.55],
            "person": 2,
        },
        {
            "t": 0.0,
            "event": "start",
            "agent": "carriage",
            "action_id": "a2",
            "action": "turn:audience",
            "resources": ["carriage"],
            "source": "default",
            "duration": 1.0,
            "heading": -20.0,
        },
        {
            "t": 1.0,
            "event": "complete",
            "agent": "carriage",
            "action_id": "a2",
            "action": "turn:audience",
        },
    ]
    body = state_at(events, 2.0, ROOM)["body"]
    assert body["gaze"]["target"] == [2.2, -0.9, 1.55]
    assert body["gaze"]["person"] == 2
    assert body["heading"] == -20.0
