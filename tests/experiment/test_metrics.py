"""Metrics on hand-made traces whose answers are worked out by hand in each test."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mentorguide.experiment.lifecycle import measure, speech_intervals, subtract, union
from mentorguide.experiment.metrics import (
    compute_metrics,
    idle_channels,
    is_default_action,
    metric_keys,
)
from mentorguide.profile import Profile, load_profile
from mentorguide.profile.loader import profile_from_dict

from .tracebuild import TraceBuilder

ISSUE_KEYS = [
    "duration_s",
    "interrupted",
    "total_actions",
    "body_nondefault",
    "body_default",
    "emotion_nondefault",
    "emotion_default",
    "idle_right_arm_pct",
    "idle_left_arm_pct",
    "idle_head_pct",
    "idle_carriage_pct",
    "idle_emotion_pct",
    "silent_animation_s",
    "ignored",
    "delayed",
    "cue_latency_s",
]


def _basic() -> TraceBuilder:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.run(0.0, 2.0, "anim:right_arm;wave;1")
    b.run(1.0, 1.5, "facial:joy", start=1.1)
    a3 = b.run(3.0, 3.5, "pose:left_arm;raised", end="cancel", by="a4")
    assert a3 == "a3"
    b.run(3.5, 5.5, "anim:left_arm;wave;1")
    b.ev(6.0, "speech_end")
    b.run(6.0, 7.0, "pose:left_arm;neutral", source="stop")
    b.ev(8.0, "done")
    return b


def test_basic_trace_every_metric(profile: Profile) -> None:
    m = compute_metrics(_basic().sorted(), profile)
    assert m.duration_s == pytest.approx(8.0)
    assert m.interrupted == 1
    assert m.total_actions == 5
    assert (m.body_nondefault, m.body_default) == (3, 1)
    assert (m.emotion_nondefault, m.emotion_default) == (1, 0)
    assert m.idle("right_arm") == pytest.approx(75.0)  # busy 0..2 of 8
    assert m.idle("left_arm") == pytest.approx(100 * (1 - 3.5 / 8))  # 3..5.5 and 6..7
    assert m.idle("head") == pytest.approx(100.0)
    assert m.idle("carriage") == pytest.approx(100.0)
    assert m.idle("emotion") == pytest.approx(95.0)  # 1.1..1.5
    assert m.silent_animation_s == pytest.approx(1.0)  # the stop move after speech end
    assert m.cue_latency_s == pytest.approx(0.1 / 4)
    assert (m.ignored, m.delayed, m.tags) == (0, 0, 4)
    assert m.by_source == {"scenario": 4, "stop": 1}


def test_as_dict_carries_the_issue_keys_in_table_order(profile: Profile) -> None:
    d = compute_metrics(_basic().sorted(), profile).as_dict()
    assert [k for k in d if k in ISSUE_KEYS] == ISSUE_KEYS
    assert list(d) == list(metric_keys(profile))
    assert d["idle_right_arm_pct"] == pytest.approx(75.0)
    json.dumps(d)


def test_action_cancelled_at_its_start_counts_as_interrupted_but_is_never_busy(
    profile: Profile,
) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.run(1.0, 1.0, "anim:right_arm;wave;1", end="cancel", by="a2")
    b.run(1.0, 3.0, "exh:mentor1_robot", resources=["right_arm"], agent="right_arm")
    b.ev(4.0, "speech_end")
    b.ev(4.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert m.interrupted == 1
    assert m.idle("right_arm") == pytest.approx(50.0)  # only 1..3 counts


def test_action_cancelled_before_it_started_is_not_interrupted_nor_counted(
    profile: Profile,
) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    pending = b.request(1.0, "anim:head;nodding;1")
    b.ev(1.0, "delay", action_id=pending, waits_for="x")
    b.ev(1.2, "cancel", action_id=pending, by="preempt")
    b.ev(2.0, "speech_end")
    b.ev(2.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert (m.interrupted, m.total_actions, m.delayed) == (0, 0, 1)
    assert m.mean_delay_s == 0.0  # it never started
    assert m.idle("head") == pytest.approx(100.0)


def test_overlapping_intervals_on_one_channel_are_not_counted_twice(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.run(0.0, 2.0, "facial:joy")  # brows + eyes, 0..2
    b.run(1.0, 3.0, "eyes:warm")  # eyes, 1..3: overlaps
    b.run(5.0, 6.0, "brows:up")
    b.ev(8.0, "speech_end")
    b.ev(10.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert m.idle("emotion") == pytest.approx(100 * (1 - 4 / 10))
    assert m.silent_animation_s == pytest.approx(0.0)
    assert m.emotion_nondefault == 3


def test_speech_pauses_make_animation_silent(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.ev(2.0, "speech_mark", name="pause", pause=1.0)
    b.run(1.5, 3.5, "anim:head;look_around;1")  # 1.0..? silent in 2..3 only
    b.ev(5.0, "speech_end")
    b.ev(5.0, "done")
    events = b.sorted()
    assert speech_intervals(events) == [(0.0, 2.0), (3.0, 5.0)]
    m = compute_metrics(events, profile)
    assert m.silent_animation_s == pytest.approx(1.0)
    assert m.speech_s == pytest.approx(4.0)


def test_several_speech_segments_leave_gaps(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.ev(2.0, "speech_end")
    b.ev(2.5, "speech_start")
    b.run(1.0, 4.0, "anim:right_arm;wave;1")
    b.ev(4.0, "speech_end")
    b.ev(4.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert m.silent_animation_s == pytest.approx(0.5)


def test_composite_counts_once_and_its_parts_give_the_busy_time(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    c = b.request(0.0, "exh:soft_gripper", priority=4, resources=["carriage", "head", "right_arm"])
    b.ev(0.0, "start", action_id=c)
    b.run(0.0, 1.0, "turn:-31.6", parent=c, priority=4)
    b.run(0.0, 0.6, "look:soft_gripper", parent=c, priority=4)
    b.run(0.5, 3.0, "point:right_arm;soft_gripper", parent=c, priority=4, agent="right_arm")
    b.ev(3.0, "complete", action_id=c)
    b.ev(4.0, "speech_end")
    b.ev(4.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert (m.total_actions, m.body_nondefault, m.tags) == (1, 1, 1)
    assert m.idle("carriage") == pytest.approx(75.0)
    assert m.idle("head") == pytest.approx(85.0)
    assert m.idle("right_arm") == pytest.approx(100 * (1 - 2.5 / 4))
    assert m.idle("left_arm") == pytest.approx(100.0)


def test_interrupted_composite_counts_once(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    c = b.request(0.0, "exh:soft_gripper", resources=["carriage", "head", "right_arm"])
    b.run(0.0, 1.0, "turn:-31.6", parent=c, end="cancel", by="preempt")
    b.ev(1.0, "cancel", action_id=c, by="preempt")
    b.ev(1.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert (m.interrupted, m.total_actions) == (1, 1)


def test_delayed_and_ignored_tags_and_cue_latency(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.run(0.0, 2.0, "anim:right_arm;wave;1", priority=3)
    late = b.request(1.6, "anim:right_arm;beckon;1", priority=3)
    b.ev(1.6, "delay", action_id=late, waits_for="a1")
    b.ev(2.0, "start", action_id=late)
    b.ev(4.0, "complete", action_id=late)
    lost = b.request(2.5, "pose:right_arm;raised")
    b.ev(2.5, "ignore", action_id=lost, reason="a2")
    b.ev(5.0, "speech_end")
    b.ev(5.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert (m.ignored, m.delayed, m.tags, m.total_actions) == (1, 1, 3, 2)
    assert m.mean_delay_s == pytest.approx(0.4)
    assert m.cue_latency_s == pytest.approx((0.0 + 0.4) / 2)
    assert m.interrupted == 0


def test_cue_latency_uses_planned_time_not_request_time(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.run(1.0, 2.0, "facial:joy", planned_t=0.8, start=1.05)
    b.ev(3.0, "done")
    assert compute_metrics(b.sorted(), profile).cue_latency_s == pytest.approx(0.25)


def test_explicit_default_tags_count_as_default_in_both_systems(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    # baseline-style explicit default behaviour tags
    b.run(0.0, 0.4, "facial:neutral")
    b.run(0.5, 1.5, "pose:both_arms;neutral")
    b.run(1.5, 2.0, "turn:audience")
    b.run(2.0, 2.6, "look:listener")
    # multi-agent default and background behaviour
    b.run(3.0, 3.5, "look:2.3,0.9,1.6", source="default")
    b.run(3.0, 3.4, "facial:neutral", source="default")
    b.run(4.0, 6.2, "anim:right_arm;slow_splash;1", source="background")
    b.run(4.0, 5.0, "pose:left_arm;attention", source="background")
    b.ev(7.0, "speech_end")
    b.ev(7.0, "done")
    m = compute_metrics(b.sorted(), profile)
    assert (m.body_default, m.body_nondefault) == (4, 2)
    assert (m.emotion_default, m.emotion_nondefault) == (2, 0)
    assert m.interrupted == 0
    assert m.by_source == {"scenario": 4, "default": 2, "background": 2}


@pytest.mark.parametrize(
    ("action", "source", "expected"),
    [
        ("pose:head_and_arms;neutral", "scenario", True),
        ("pose:right_arm;right", "background", False),
        ("pose:right_arm;right", "default", True),
        ("pose:right_arm;neutral", "stop", True),
        ("look:audience", "scenario", True),
        ("look:soft_gripper", "scenario", False),
        ("turn:25", "scenario", False),
        ("eyes:neutral", "scenario", True),
        ("brows:up", "scenario", False),
        ("exh:soft_gripper", "scenario", False),
        ("", "scenario", False),
    ],
)
def test_is_default_action(profile: Profile, action: str, source: str, expected: bool) -> None:
    assert is_default_action(action, source, profile) is expected


def test_trace_without_done_ends_at_its_last_event(profile: Profile) -> None:
    b = TraceBuilder()
    b.ev(1.0, "speech_start")
    b.request(2.0, "anim:right_arm;wave;1")
    b.ev(2.0, "start", action_id="a1")  # still running when the trace ends
    b.ev(5.0, "speech_end")
    m = compute_metrics(b.sorted(), profile)
    assert m.duration_s == pytest.approx(4.0)
    assert m.idle("right_arm") == pytest.approx(25.0)


def test_empty_trace_is_all_idle(profile: Profile) -> None:
    m = compute_metrics([], profile)
    assert m.duration_s == 0.0
    assert all(v == 100.0 for v in m.idle_pct.values())
    assert m.total_actions == 0


def test_unknown_idle_channel_names_the_ones_there_are(profile: Profile) -> None:
    m = compute_metrics([], profile)
    with pytest.raises(KeyError, match="right_arm"):
        m.idle("tail")


def test_channels_come_from_the_profile(profile: Profile) -> None:
    assert idle_channels(profile) == {
        "right_arm": ("right_arm",),
        "left_arm": ("left_arm",),
        "head": ("head",),
        "carriage": ("carriage",),
        "emotion": ("brows", "eyes"),
    }
    other = profile_from_dict(
        {
            "robot": {"name": "tiny"},
            "tags": {
                "pose": {"priority": 2, "duration": 1.0},
                "facial": {"priority": 2, "agent": "face", "duration": 0.3, "values": ["neutral"]},
            },
            "agent": [
                {"name": "body"},
                {"name": "arm", "parent": "body", "resources": ["arm"], "poses": ["neutral"]},
                {"name": "neck", "parent": "body", "resources": ["neck"], "poses": ["neutral"]},
                {"name": "face", "resources": ["screen"]},
            ],
        }
    )
    assert idle_channels(other) == {"arm": ("arm",), "neck": ("neck",), "screen": ("screen",)}
    b = TraceBuilder()
    b.ev(0.0, "speech_start")
    b.run(0.0, 1.0, "facial:joy", agent="face", resources=["screen"])
    b.run(0.0, 2.0, "pose:arm;raised", resources=["arm"])
    b.ev(4.0, "done")
    m = compute_metrics(b.sorted(), other)
    assert m.as_dict()["idle_screen_pct"] == pytest.approx(75.0)
    assert m.as_dict()["idle_arm_pct"] == pytest.approx(50.0)
    assert (m.emotion_nondefault, m.body_nondefault) == (1, 1)


def test_interval_algebra() -> None:
    assert union([(0, 1), (1, 2), (3, 3), (2.5, 4)]) == [(0, 2), (2.5, 4)]
    assert subtract([(0, 10)], [(1, 2), (5, 20)]) == [(0, 1), (2, 5)]
    assert measure([(0, 2), (1, 3)]) == 3


def test_reads_a_trace_file_written_as_jsonl(profile: Profile, tmp_path: Path) -> None:
    from mentorguide.trace import read_trace, write_trace

    path = write_trace(_basic().sorted(), tmp_path / "t.jsonl")
    assert compute_metrics(read_trace(path), profile) == compute_metrics(_basic().sorted(), profile)


def test_profile_fixture_is_mentor1() -> None:
    assert load_profile("mentor1").name == "MENTOR-1"
