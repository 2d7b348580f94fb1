"""SPEC §4 rule 6 through the player: the tags of one word are decided together."""

from __future__ import annotations

from typing import Any

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from mentorguide.control import check_trace
from mentorguide.language import parse
from mentorguide.player.session import run
from mentorguide.player.timeline import Timeline
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_tour
from scenario_gen import scenario_texts

MENTOR1 = load_profile("mentor1")
SEQUENTIAL = MENTOR1.with_control(same_instant="sequential")
TOUR = load_tour(bundled_corpus_path() / "tour.toml")


def _zero_time_preemptions(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Cancels, by a request, of an action that started at that same instant."""
    started = {e["action_id"]: e["t"] for e in events if e["event"] == "start"}
    return [
        e
        for e in events
        if e["event"] == "cancel"
        and e.get("by") not in ("stop", "preempt")
        and started.get(e["action_id"]) == e["t"]
    ]


TEXT = "<pose:right_arm;raised> <anim:right_arm;wave;1> Hello, everyone. Nice to see you."


def test_a_tag_pair_on_one_word_is_decided_together() -> None:
    events = run(TEXT, profile=MENTOR1, tour=TOUR).trace.events
    ignored = [e for e in events if e.get("reason") == "same_instant"]
    assert [e["action"] for e in ignored] == ["pose:right_arm;raised"]
    anim = next(e for e in events if e["event"] == "start" and e["action"].startswith("anim"))
    assert ignored[0]["by"] == anim["action_id"]
    assert _zero_time_preemptions(events) == []
    assert check_trace(events, MENTOR1) == []


def test_sequential_plays_the_pair_one_by_one() -> None:
    events = run(TEXT, profile=SEQUENTIAL, tour=TOUR).trace.events
    zero = _zero_time_preemptions(events)
    assert [e["action"] for e in zero] == ["pose:right_arm;raised"]
    assert not [e for e in events if e.get("reason") == "same_instant"]
    assert check_trace(events, SEQUENTIAL) == []


def test_without_a_plan_tags_with_only_punctuation_between_are_one_instant() -> None:
    s = parse(
        "<facial:joy>, <anim:head;nodding;1> Yes <look:audience> and, <pose:head;up> so",
        MENTOR1,
        TOUR,
    )
    groups = Timeline.build(s).instants(s.text)
    sizes = [len(groups[f"t{i}"]) for i in range(4)]
    assert sizes == [2, 2, 1, 1]


def test_with_a_plan_the_send_time_makes_the_instant() -> None:
    from mentorguide.clock import LoopClock, VirtualClock
    from mentorguide.player.speech.timing_model import TimingModel

    s = parse(
        "<facial:joy> <anim:head;nodding;1> Yes <look:audience> and <pose:head;up> so",
        MENTOR1,
        TOUR,
    )

    async def body() -> dict[str, Any]:
        plan = await TimingModel(LoopClock()).prepare(s.utterance())
        return Timeline.build(s, plan).instants(s.text)

    groups = VirtualClock().run(body)
    assert [len(groups[f"t{i}"]) for i in range(4)] == [2, 2, 1, 1]


@example(  # hypothesis found it: the winner exh delayed, planned again on the right arm
    text="welcome " * 14 + "<pose:right_arm;neutral> <look:mentor1_robot> welcome "
    "<pose:right_arm;neutral> <exh:mentor1_robot> <exh:surgical_robot_model> welcome",
    seed=0,
)
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=scenario_texts(MENTOR1, TOUR), seed=st.integers(0, 2))
def test_no_action_starts_and_is_cancelled_at_one_instant(text: str, seed: int) -> None:
    events = run(text, profile=MENTOR1, tour=TOUR, seed=seed).trace.events
    assert _zero_time_preemptions(events) == []
    assert check_trace(events, MENTOR1) == []


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=scenario_texts(MENTOR1, TOUR))
def test_the_invariants_hold_one_by_one_too(text: str) -> None:
    events = run(text, profile=SEQUENTIAL, tour=TOUR).trace.events
    assert check_trace(events, SEQUENTIAL) == []
