"""The trace checker catches each invariant's violation, and passes a clean trace."""

from __future__ import annotations

from typing import Any

import pytest

from mentorguide.control import check_trace
from mentorguide.profile import Profile


def _ev(
    t: float, event: str, aid: str, action: str, priority: int, resources: list[str], **kw: Any
) -> dict[str, Any]:
    agent = kw.pop("agent", action.split(":")[1].split(";")[0] if ";" in action else "emotion")
    return {
        "t": t,
        "event": event,
        "agent": agent,
        "action_id": aid,
        "action": action,
        "priority": priority,
        "resources": resources,
        "source": kw.pop("source", "scenario"),
        **kw,
    }


WAVE = ("anim:right_arm;wave;1", 3, ["right_arm"])
POSE = ("pose:right_arm;raised", 2, ["right_arm"])


_SAFE_WAVES = (
    (
        ("head", "pose:head;neutral", ["head"]),
        ("right_arm", "pose:right_arm;neutral", ["right_arm"]),
        ("left_arm", "pose:left_arm;neutral", ["left_arm"]),
        ("carriage", "turn:audience", ["carriage"]),
        ("emotion", "facial:neutral", ["brows", "eyes"]),
    ),
    (("brows", "brows:neutral", ["brows"]), ("eyes", "eyes:neutral", ["eyes"])),
)
"""MENTOR-1's safe states: the face first, then its brows and eyes (they share it)."""


def _safe_stop(t: float, n: int = 10) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for w, wave in enumerate(_SAFE_WAVES):
        t0 = t + 0.5 * w
        ends = []
        for i, (agent, action, resources) in enumerate(wave):
            aid = f"s{n + 10 * w + i}"
            args = (action, 100, resources)
            out += [
                _ev(t0, "request", aid, *args, source="stop", agent=agent),
                _ev(t0, "start", aid, *args, source="stop", agent=agent, duration=0.5),
            ]
            ends.append(_ev(t0 + 0.5, "complete", aid, *args, source="stop", agent=agent))
        out += ends  # written in time order (O1)
    return out


def _problems(profile: Profile, events: list[dict[str, Any]]) -> str:
    return " | ".join(check_trace(events, profile))


def test_clean_trace_passes(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *POSE),
        _ev(0, "start", "a1", *POSE, duration=1.0),
        _ev(0.2, "request", "a2", *WAVE),
        _ev(0.2, "cancel", "a1", *POSE, by="a2"),
        _ev(0.2, "start", "a2", *WAVE, duration=2.0),
        _ev(1.8, "request", "a3", *WAVE),
        _ev(1.8, "delay", "a3", *WAVE, waits_for="a2"),
        _ev(2.2, "complete", "a2", *WAVE),
        _ev(2.2, "start", "a3", *WAVE, duration=2.0),
        _ev(2.5, "request", "a4", *POSE),
        _ev(2.5, "ignore", "a4", *POSE, reason="a3"),
        _ev(4.2, "complete", "a3", *WAVE),
    ]
    assert check_trace(events, profile) == []


def test_i1_two_holders_of_one_resource(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *POSE),
        _ev(0, "start", "a1", *POSE, duration=1.0),
        _ev(0.5, "request", "a2", *WAVE),
        _ev(0.5, "start", "a2", *WAVE, duration=2.0),
    ]
    assert "I1" in _problems(profile, events)


def test_i1_problems_come_in_the_same_order_in_every_process(profile: Profile) -> None:
    # a set's order follows the per-process string hash: the holders and the resources of
    # a start are reported sorted, so a report reads the same whatever PYTHONHASHSEED is
    both = ("pose:right_arm;raised", 2, ["right_arm", "left_arm"])
    events = []
    for i in range(8):
        events += [
            _ev(0, "request", f"h{i}", *both, agent=f"x{i}"),
            _ev(0, "start", f"h{i}", *both, agent=f"x{i}", duration=1.0),
        ]
    last = [p for p in check_trace(events, profile) if p.startswith("I1: h7 ")]
    held = [(p.split("resource '")[1].split("'")[0], p.split(" held by ")[1][:2]) for p in last]
    assert held == sorted(held) and len(held) == 14


def test_i1_allows_a_part_on_its_parents_resources(profile: Profile) -> None:
    exh = ("exh:soft_gripper", 4, ["right_arm"])
    point = ("point:right_arm;soft_gripper", 4, ["right_arm"])
    events = [
        _ev(0, "request", "a1", *exh, agent="android"),
        _ev(0, "start", "a1", *exh, agent="android", duration=2.5),
        _ev(0, "request", "a2", *point, parent="a1"),
        _ev(0, "start", "a2", *point, parent="a1", duration=2.5),
    ]
    assert check_trace(events, profile) == []


def test_i2_cancel_by_equal_priority(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *WAVE),
        _ev(0, "start", "a1", *WAVE, duration=2.0),
        _ev(0.2, "request", "a2", *WAVE),
        _ev(0.2, "cancel", "a1", *WAVE, by="a2"),
        _ev(0.2, "start", "a2", *WAVE, duration=2.0),
    ]
    assert "I2" in _problems(profile, events)


def test_i3_ignore_for_a_lower_priority_action(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *POSE),
        _ev(0, "start", "a1", *POSE, duration=1.0),
        _ev(0.2, "request", "a2", *WAVE),
        _ev(0.2, "ignore", "a2", *WAVE, reason="a1"),
    ]
    assert "I3" in _problems(profile, events)


def test_i3_judges_an_ignore_on_the_resources_it_was_decided_on(profile: Profile) -> None:
    """A delayed exh is planned again when handled again: its ignore names the
    resources of that plan (the right arm), which conflict with the pose it names,
    although its request named the mirror arm's."""
    exh = ("exh:surgical_robot_model", 4)
    pose = ("pose:right_arm;neutral", 5, ["right_arm"])
    planned, replanned = ["carriage", "head", "left_arm"], ["carriage", "head", "right_arm"]
    events = [
        _ev(0.15, "request", "a5", *exh, planned, agent="android"),
        _ev(0.15, "request", "a6", *pose),
        _ev(0.15, "start", "a6", *pose, duration=1.0),
        _ev(0.15, "ignore", "a5", *exh, replanned, agent="android", reason="a6"),
    ]
    assert check_trace(events, profile) == []
    left = _ev(0.15, "ignore", "a5", *exh, planned, agent="android", reason="a6")
    still_left = [*events[:3], left]
    assert any(p.startswith("I3: a5") for p in check_trace(still_left, profile))


def test_i3_judges_a_same_instant_loser_on_the_winners_delayed_plan(profile: Profile) -> None:
    """Rule 6 with a delayed exh: delayed, the exh plans its arm again (the right arm,
    once the exh it superseded no longer holds the left); the same-word pose on the
    right arm loses to that plan, although the exh's request named the left arm."""
    exh = ("exh:surgical_robot_model", 4)
    pose = ("pose:right_arm;neutral", 2, ["right_arm"])
    look = ("look:mentor1_robot", 2, ["head"])
    planned, replanned = ["carriage", "head", "left_arm"], ["carriage", "head", "right_arm"]
    head = [
        _ev(7.5, "request", "a6", *look, agent="head"),
        _ev(7.5, "start", "a6", *look, agent="head", duration=0.6),
    ]
    asks = [
        _ev(7.7, "request", "a7", *pose),
        _ev(7.7, "request", "a9", *exh, planned, agent="android"),
    ]
    loser = _ev(7.7, "ignore", "a7", *pose, reason="same_instant", rule="same_instant", by="a9")
    delay = _ev(7.7, "delay", "a9", *exh, replanned, agent="android", waits_for="a6")
    assert check_trace([*head, *asks, delay, loser], profile) == []
    delay_left = _ev(7.7, "delay", "a9", *exh, planned, agent="android", waits_for="a6")
    problems = check_trace([*head, *asks, delay_left, loser], profile)
    assert any(p.startswith("I3: a7") for p in problems)


def test_i3_ignore_without_a_known_reason(profile: Profile) -> None:
    events = [_ev(0, "request", "a1", *POSE), _ev(0, "ignore", "a1", *POSE, reason="felt like it")]
    assert "I3" in _problems(profile, events)


def test_i4_two_terminal_events(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *POSE),
        _ev(0, "start", "a1", *POSE, duration=1.0),
        _ev(1, "complete", "a1", *POSE),
        _ev(1, "fail", "a1", *POSE, reason="x"),
    ]
    assert "I4" in _problems(profile, events)


def test_i5_nearly_done_action_cancelled(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *WAVE),
        _ev(0, "start", "a1", *WAVE, duration=2.0),
        _ev(1.8, "request", "a2", "anim:right_arm;wave;1", 5, ["right_arm"]),
        _ev(1.8, "cancel", "a1", *WAVE, by="a2"),
        _ev(1.8, "start", "a2", "anim:right_arm;wave;1", 5, ["right_arm"], duration=2.0),
    ]
    assert "I5" in _problems(profile, events)


def test_i5_delayed_request_starting_too_early(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *WAVE),
        _ev(0, "start", "a1", *WAVE, duration=2.0),
        _ev(1.8, "request", "a2", *WAVE),
        _ev(1.8, "delay", "a2", *WAVE, waits_for="a1"),
        _ev(1.9, "start", "a2", *WAVE, duration=2.0),
    ]
    assert "I5" in _problems(profile, events)


@pytest.mark.parametrize("with_safe_poses", [True, False])
def test_i6_stop_leaves_something_running_or_no_safe_pose(
    profile: Profile, with_safe_poses: bool
) -> None:
    events = [
        _ev(0, "request", "a1", *WAVE),
        _ev(0, "start", "a1", *WAVE, duration=2.0),
        _ev(0, "request", "a2", "facial:joy", 2, ["brows", "eyes"]),
        _ev(0, "start", "a2", "facial:joy", 2, ["brows", "eyes"], duration=0.4),
        _ev(0.1, "cancel", "a1", *WAVE, by="stop"),
    ]
    if with_safe_poses:
        events += _safe_stop(0.1)
    events.append(_ev(0.4, "complete", "a2", "facial:joy", 2, ["brows", "eyes"]))
    problems = _problems(profile, events)
    assert "I6" in problems
    assert ("did not send" in problems) is not with_safe_poses


def test_i7_start_while_stopped(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *WAVE),
        _ev(0, "start", "a1", *WAVE, duration=2.0),
        _ev(0.1, "cancel", "a1", *WAVE, by="stop"),
        *_safe_stop(0.1),
        _ev(2, "request", "a2", *POSE),
        _ev(2, "start", "a2", *POSE, duration=1.0),
        _ev(3, "complete", "a2", *POSE),
    ]
    assert "I7" in _problems(profile, events)


def test_speech_start_ends_the_stopped_period(profile: Profile) -> None:
    events = [
        _ev(0, "request", "a1", *WAVE),
        _ev(0, "start", "a1", *WAVE, duration=2.0),
        _ev(0.1, "cancel", "a1", *WAVE, by="stop"),
        *_safe_stop(0.1),
        {"t": 2.0, "event": "speech_start"},
        _ev(2, "request", "a2", *POSE),
        _ev(2, "start", "a2", *POSE, duration=1.0),
        _ev(3, "complete", "a2", *POSE),
    ]
    assert check_trace(events, profile) == []


def test_o1_time_going_back_is_caught(profile: Profile) -> None:
    events = [
        _ev(1.0, "request", "a1", *POSE),
        _ev(1.0, "start", "a1", *POSE, duration=1.0),
        _ev(0.5, "request", "a2", *POSE),
        _ev(0.5, "ignore", "a2", *POSE, reason="a1"),
    ]
    assert "O1: event 3 (request a2) at t=0.5 is written after event 2 at t=1.0" in _problems(
        profile, events
    )


# The issue's trace (real time, under load): the cancel of a85 was stamped after the
# start of a87 that pre-empted it, and written first, so t went back in the file.
_LEFT_ANIM = ("anim:left_arm;scratch_myself;1", 1, ["left_arm"])
_LEFT_WAVE = ("anim:left_arm;wave;1", 3, ["left_arm"])


def test_o2_the_issues_cancel_stamped_after_the_start_is_caught(profile: Profile) -> None:
    events = [
        _ev(20.0, "request", "a85", *_LEFT_ANIM, source="background"),
        _ev(20.0, "start", "a85", *_LEFT_ANIM, source="background", duration=2.8),
        _ev(29.303347, "request", "a87", *_LEFT_WAVE),
        _ev(29.303375, "cancel", "a85", *_LEFT_ANIM, source="background", by="a87"),
        _ev(29.303347, "start", "a87", *_LEFT_WAVE, duration=2.0),
    ]
    found = _problems(profile, events)
    assert "O1: event 5 (start a87) at t=29.303347" in found
    assert "O2: a85 was cancelled by a87 at t=29.303375, later than a87 started" in found


def test_o2_a_cancel_written_after_the_start_it_makes_room_for_is_caught(
    profile: Profile,
) -> None:
    events = [
        _ev(0.0, "request", "a1", *POSE),
        _ev(0.0, "start", "a1", *POSE, duration=1.0),
        _ev(0.2, "request", "a2", *WAVE),
        _ev(0.2, "start", "a2", *WAVE, duration=2.0),
        _ev(0.2, "cancel", "a1", *POSE, by="a2"),
    ]
    found = _problems(profile, events)
    assert "O2: a1 (pose:right_arm;raised) cancelled by a2 at t=0.2 is written after a2" in found
    assert "O1" not in found  # same t: only the causal order is wrong
