"""The pure step: a trace becomes one interval per executed action, words, spans, state."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.export.model import Room, build_recording, room_from_tour
from mentorguide.tour import Tour

Events = list[dict[str, Any]]


def expected_intervals(events: Events) -> list[tuple[str, str, float, float, str]]:
    """(scope/action_id, action, start, end, outcome) from the raw events, independently:
    a start and the next terminal event of the same id; a scenario ends at ``done``."""
    out = []
    scope = 0
    open_: dict[str, dict[str, Any]] = {}
    last = max((float(e["t"]) for e in events if "t" in e), default=0.0)
    for e in events:
        if e["event"] == "done":
            scope += 1
        aid = e.get("action_id")
        if aid is None:
            continue
        if e["event"] == "start":
            open_[f"{scope}/{aid}"] = e
        elif e["event"] in ("complete", "cancel", "fail") and f"{scope}/{aid}" in open_:
            s = open_.pop(f"{scope}/{aid}")
            out.append((f"{scope}/{aid}", s["action"], s["t"], e["t"], e["event"]))
    for key, s in open_.items():
        out.append((key, s["action"], s["t"], last, "unfinished"))
    return sorted(out, key=lambda r: (r[2], r[3], r[0]))


@pytest.mark.parametrize(
    "name", ["mentor1_robot", "soft_gripper", "3d_printer_lab", "baseline", "conflicts"]
)
def test_every_executed_action_is_exactly_one_interval(
    name: str, scenario_traces: dict[str, Events], tour: Tour
) -> None:
    events = scenario_traces[name]
    rec = build_recording(events, room_from_tour(tour))
    got = [(i.key, i.action, i.start, i.end, i.outcome) for i in rec.intervals]
    assert got == expected_intervals(events)
    assert len(got) == sum(e["event"] == "start" for e in events)
    assert len({i.key for i in rec.intervals}) == len(rec.intervals)


def test_words_end_where_the_next_word_or_pause_begins(scenario_traces: dict[str, Events]) -> None:
    events = scenario_traces["mentor1_robot"]
    rec = build_recording(events)
    words = [e for e in events if e.get("mark") == "word"]
    assert [w.text for w in rec.words] == [w["text"] for w in words]
    assert [w.t for w in rec.words] == [w["t"] for w in words]
    for a, b in zip(rec.words, rec.words[1:], strict=False):
        assert a.t <= a.end <= b.t


def test_decisions_of_the_conflict_scenario(scenario_traces: dict[str, Events]) -> None:
    events = scenario_traces["conflicts"]
    rec = build_recording(events)
    assert rec.header is not None and rec.header["schema"] == 2
    ignored = [d for d in rec.decisions if d.kind == "ignore"]
    assert len(ignored) == sum(e["event"] == "ignore" for e in events) >= 1
    delegated = [d for d in rec.decisions if d.kind == "delegate"]
    assert len(delegated) == sum(e["event"] == "delegate" for e in events)
    assert rec.start == 0.0 and rec.end == events[-1]["t"]


def test_exh_turns_the_robot_and_points_at_the_exhibit(
    scenario_traces: dict[str, Events], tour: Tour
) -> None:
    rec = build_recording(scenario_traces["conflicts"], room_from_tour(tour))
    exhibit = tour.exhibit("mentor1_robot")
    assert exhibit is not None
    assert any(p.target == exhibit.position for p in rec.pointings)
    assert any(g.target == exhibit.position for g in rec.gazes)
    turn = next(i for i in rec.intervals if i.action.startswith("turn:") and i.parent)
    heading = float(turn.action.split(":")[1])
    after = [p for p in rec.poses if p.t <= turn.end][-1]
    assert after.torso == pytest.approx(heading, abs=1e-6)  # the turn is in the robot's frame
    assert after.heading == 0.0  # the base did not move
    assert rec.poses == sorted(rec.poses, key=lambda p: p.t)


def test_recorded_targets_win_over_the_tour() -> None:
    """Traces with SPEC §7's target/heading/person on start use them as recorded."""
    events: Events = [
        {"event": "header", "schema": 2, "clock": "virtual"},
        {
            "t": 0.0,
            "event": "start",
            "agent": "head",
            "action_id": "a1",
            "action": "look:listener",
            "person": 3,
            "target": [1.0, 2.0, 1.5],
            "resources": ["head"],
            "source": "default",
        },
        {
            "t": 0.5,
            "event": "complete",
            "agent": "head",
            "action_id": "a1",
            "action": "look:listener",
        },
        {
            "t": 1.0,
            "event": "start",
            "agent": "carriage",
            "action_id": "a2",
            "action": "turn:audience",
            "heading": 42.0,
            "resources": ["carriage"],
        },
        {"t": 1.5, "event": "progress", "agent": "carriage", "action_id": "a2", "progress": 0.5},
        {
            "t": 2.0,
            "event": "complete",
            "agent": "carriage",
            "action_id": "a2",
            "action": "turn:audience",
        },
        {"t": 2.0, "event": "done"},
    ]
    rec = build_recording(events, Room(audience=((5.0, 5.0, 1.0),)))
    assert rec.gazes[0].target == (1.0, 2.0, 1.5) and rec.gazes[0].person == 3
    assert not rec.gazes[0].approximate
    assert [p.torso for p in rec.poses] == [0.0, 21.0, 42.0]


def test_old_traces_resolve_targets_against_the_tour() -> None:
    room = Room(audience=((2.0, 0.0, 1.6), (2.0, 2.0, 1.6)), exhibits={"vase": (0.0, 3.0, 1.0)})
    events: Events = [
        {"t": 0.0, "event": "start", "agent": "head", "action_id": "a1", "action": "look:vase"},
        {"t": 0.1, "event": "start", "agent": "carriage", "action_id": "a2", "action": "turn:vase"},
        {"t": 0.2, "event": "complete", "agent": "carriage", "action_id": "a2"},
        {"t": 0.3, "event": "start", "agent": "head", "action_id": "a3", "action": "look:listener"},
        {"t": 0.4, "event": "start", "agent": "head", "action_id": "a4", "action": "look:1,2,3"},
    ]
    rec = build_recording(events, room)
    assert [g.target for g in rec.gazes] == [(0.0, 3.0, 1.0), (2.0, 1.0, 1.6), (1.0, 2.0, 3.0)]
    assert [g.approximate for g in rec.gazes] == [False, True, False]
    assert rec.poses[-1].torso == pytest.approx(90.0)
    assert [i.outcome for i in rec.intervals] == [
        "unfinished",
        "complete",
        "unfinished",
        "unfinished",
    ]


def test_tour_trace_has_exhibits_navigation_and_scoped_ids(tour_events: Events, tour: Tour) -> None:
    rec = build_recording(tour_events, room_from_tour(tour))
    exhibits = [s for s in rec.spans if s.kind == "exhibit"]
    assert [(s.label, s.outcome) for s in exhibits] == [
        ("mentor1_robot", "presented"),
        ("soft_gripper", "presented"),
        ("nowhere", "skipped"),
    ]
    navs = [s for s in rec.spans if s.kind == "nav"]
    assert [n.outcome for n in navs] == ["done", "done", "fail"]
    assert navs[0].end - navs[0].start == pytest.approx(2.0)
    # both exhibits count from a1: scoped keys keep every action apart
    assert len({i.key for i in rec.intervals}) == len(rec.intervals)
    assert len(rec.intervals) == sum(e["event"] == "start" for e in tour_events)
    assert {i.exhibit for i in rec.intervals} == {"mentor1_robot", "soft_gripper"}
    for i in rec.intervals:
        span = next(s for s in exhibits if s.label == i.exhibit)
        assert span.start <= i.start <= i.end <= span.end
    # navigation moved the base: the pose after the first nav_done is its goal
    nav_done = next(e for e in tour_events if e["event"] == "nav_done")
    at = [p for p in rec.poses if p.t <= nav_done["t"]][-1]
    assert (at.x, at.y) == (nav_done["pose"][0], nav_done["pose"][1])
    halfway = [p for p in rec.poses if p.t == pytest.approx(1.0)]
    assert halfway and (halfway[0].x, halfway[0].y) == pytest.approx((0.5, 0.0))


# ------------------------------------------------------------------ hypothesis

_OUTCOMES = ("complete", "cancel", "fail", None, "ignore")


@st.composite
def lifecycles(draw: st.DrawFn) -> Events:
    """Random action lives on a few agents, merged in time order (ties keep causality)."""
    n = draw(st.integers(1, 12))
    rows: list[tuple[float, int, dict[str, Any]]] = []
    seq = 0
    for k in range(n):
        aid = f"a{k + 1}"
        agent = draw(st.sampled_from(("head", "right_arm", "emotion", "carriage")))
        action = {
            "head": "look:audience",
            "right_arm": "anim:right_arm;wave;1",
            "emotion": "facial:joy",
            "carriage": "turn:10",
        }[agent]
        base = {
            "agent": agent,
            "action_id": aid,
            "action": action,
            "source": "scenario",
            "priority": 2,
        }
        t0 = draw(st.integers(0, 2000)) / 100
        outcome = draw(st.sampled_from(_OUTCOMES))
        rows.append((t0, seq, {"t": t0, "event": "request", **base}))
        seq += 1
        if outcome == "ignore":
            rows.append((t0, seq, {"t": t0, "event": "ignore", "reason": "busy", **base}))
            seq += 1
            continue
        start = t0 + draw(st.integers(0, 300)) / 100
        if start > t0:
            rows.append((t0, seq, {"t": t0, "event": "delay", "waits_for": "a0", **base}))
            seq += 1
        rows.append((start, seq, {"t": start, "event": "start", **base}))
        seq += 1
        length = draw(st.integers(0, 400)) / 100
        for j in range(draw(st.integers(0, 3))):
            pt = start + length * (j + 1) / 4
            rows.append((pt, seq, {"t": pt, "event": "progress", "progress": (j + 1) / 4, **base}))
            seq += 1
        if outcome is not None:
            rows.append((start + length, seq, {"t": start + length, "event": outcome, **base}))
            seq += 1
    rows.sort(key=lambda r: (r[0], r[1]))
    return [r[2] for r in rows]


@settings(max_examples=150, deadline=None)
@given(lifecycles())
def test_intervals_match_the_lifecycles(events: Events) -> None:
    rec = build_recording(events)
    got = [(i.key, i.action, i.start, i.end, i.outcome) for i in rec.intervals]
    assert got == expected_intervals(events)
    delays = [d for d in rec.decisions if d.kind == "delay"]
    starts = {e["action_id"]: e["t"] for e in events if e["event"] == "start"}
    for d in delays:
        assert d.until == starts[d.action_id]
    assert sum(d.kind == "ignore" for d in rec.decisions) == sum(
        e["event"] == "ignore" for e in events
    )


def test_a_live_pause_begins_at_since() -> None:
    events: Events = [
        {"t": 0.0, "event": "speech_mark", "mark": "word", "text": "Hello"},
        {"t": 2.0, "event": "speech_mark", "mark": "pause", "pause": 1.5, "since": 0.5},
        {"t": 2.0, "event": "speech_mark", "mark": "word", "text": "again"},
        {"t": 2.4, "event": "speech_end"},
    ]
    rec = build_recording(events)
    assert [(w.text, w.t, w.end) for w in rec.words] == [("Hello", 0.0, 0.5), ("again", 2.0, 2.4)]
    pause = next(m for m in rec.marks if m.kind == "pause")
    assert (pause.t, pause.end) == (0.5, 2.0)


def test_a_turn_after_navigation_is_relative_to_the_base() -> None:
    """SPEC §10: bearings come from the current pose; a turn heading is in the robot's
    frame, so at a stand facing +y (90°) the robot faces 90° + the turn."""
    room = Room(audience=((0.0, 5.0, 1.6),))
    events: Events = [
        {"t": 0.0, "event": "tour_start", "pose": [0.0, 0.0, 0.0]},
        {"t": 0.0, "event": "nav_start", "start": [0.0, 0.0, 0.0], "goal": [2.0, 0.0, 90.0]},
        {"t": 1.0, "event": "nav_done", "pose": [2.0, 0.0, 90.0]},
        {
            "t": 1.0,
            "event": "start",
            "agent": "carriage",
            "action_id": "1.a1",
            "action": "turn:10",
            "heading": 10.0,
        },
        {"t": 1.5, "event": "complete", "agent": "carriage", "action_id": "1.a1"},
        # an old trace's turn:audience: the bearing from the stand, minus the base heading
        {
            "t": 2.0,
            "event": "start",
            "agent": "carriage",
            "action_id": "1.a2",
            "action": "turn:audience",
        },
        {"t": 2.5, "event": "complete", "agent": "carriage", "action_id": "1.a2"},
    ]
    rec = build_recording(events, room)
    after_turn = [p for p in rec.poses if p.t <= 1.5][-1]
    assert (after_turn.x, after_turn.y, after_turn.heading) == (2.0, 0.0, 90.0)
    assert after_turn.facing == pytest.approx(100.0)
    # the listeners moved with the robot: (0, 5) seen from (0, 0, 0°) is (-3, 0) from (2, 0, 90°)
    assert rec.audiences[-1].positions[0] == pytest.approx((-3.0, 0.0, 1.6))
    bearing = math.degrees(math.atan2(0.0, -5.0))  # from (2, 0) to them
    assert rec.poses[-1].facing == pytest.approx(bearing)


def test_the_audience_follows_the_robot_to_each_stand() -> None:
    """SPEC §10: without an exhibit's own audience the tour's moves rigidly with the robot."""
    room = Room(
        audience=((2.0, 0.0, 1.6),),
        exhibits={"vase": (0.0, 3.0, 1.0), "bust": (5.0, 5.0, 1.0)},
        exhibit_audience={"bust": ((6.0, 4.0, 1.7),)},
    )
    events: Events = [
        {"t": 0.0, "event": "tour_start", "pose": [0.0, 0.0, 0.0]},
        {
            "t": 0.0,
            "event": "nav_start",
            "exhibit": "vase",
            "start": [0.0, 0.0, 0.0],
            "goal": [1.0, 1.0, 90.0],
        },
        {"t": 2.0, "event": "nav_done", "exhibit": "vase", "pose": [1.0, 1.0, 90.0]},
        {"t": 2.0, "event": "exhibit_start", "exhibit": "vase", "pose": [1.0, 1.0, 90.0]},
        {
            "t": 2.1,
            "event": "start",
            "agent": "head",
            "action_id": "1.a1",
            "action": "look:audience",
        },
        {"t": 3.0, "event": "exhibit_done", "exhibit": "vase", "outcome": "presented"},
        {
            "t": 3.0,
            "event": "nav_start",
            "exhibit": "bust",
            "start": [1.0, 1.0, 90.0],
            "goal": [4.0, 4.0, 0.0],
        },
        {"t": 5.0, "event": "nav_done", "exhibit": "bust", "pose": [4.0, 4.0, 0.0]},
    ]
    rec = build_recording(events, room)
    moved = [a.positions for a in rec.audiences]
    assert moved[0][0] == pytest.approx((1.0, 3.0, 1.6))  # 2 m in front, turned to +y
    assert rec.gazes[0].target == pytest.approx((1.0, 3.0, 1.6))
    assert moved[-1] == ((6.0, 4.0, 1.7),)  # the exhibit's own listeners


def test_questions_and_answers_are_spans() -> None:
    events: Events = [
        {
            "t": 1.0,
            "event": "question",
            "text": "How heavy is it?",
            "person": 2,
            "source": "script",
        },
        {
            "t": 3.5,
            "event": "answer",
            "text": "About two kilos.",
            "source": "offline",
            "latency": 2.5,
        },
        {"t": 9.0, "event": "question", "text": "And the price?", "source": "script"},
    ]
    rec = build_recording(events)
    got = [(s.kind, s.label, s.start, s.end, s.outcome) for s in rec.spans]
    assert got == [
        ("question", "2: How heavy is it?", 1.0, 3.5, "answered"),
        ("answer", "About two kilos.", 3.5, 3.5, "offline"),
        ("question", "And the price?", 9.0, 9.0, "unanswered"),
    ]
