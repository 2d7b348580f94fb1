"""Property test: on random tag streams the baseline follows its one rule and the invariants."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import VirtualClock
from mentorguide.control import check_trace
from mentorguide.experiment.baseline import BaselineController
from mentorguide.experiment.lifecycle import action_records
from mentorguide.language import parse_action
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus
from mentorguide.trace import Trace, TraceEvent

PROFILE = load_profile("mentor1")
TOUR = load_corpus(bundled_corpus_path()).tour
TAGS = [
    "anim:right_arm;wave;1",
    "anim:left_arm;count_on_fingers;2",
    "pose:both_arms;open_arms",
    "pose:head_and_arms;proud",
    "anim:head;nodding;3",
    "look:listener",
    "look:soft_gripper",
    "turn:audience",
    "turn:-40",
    "facial:joy",
    "brows:up",
    "eyes:warm",
    "exh:soft_gripper",
    "exh:mentor1_robot",
]

streams = st.lists(
    st.tuples(st.integers(0, 30).map(lambda k: k / 10), st.sampled_from(TAGS)),
    min_size=1,
    max_size=25,
)


def _run(stream: list[tuple[float, str]]) -> list[TraceEvent]:
    clock = VirtualClock()
    trace = Trace()

    async def main() -> None:
        clock.start()
        trace.bind_clock(clock.now)
        trace.emit("speech_start")
        ctl = BaselineController(PROFILE, SimRobot(PROFILE), clock=clock, trace=trace, tour=TOUR)
        ctl.activate()
        for gap, tag in stream:
            await clock.sleep(gap)
            ctl.request(parse_action(tag), planned_t=clock.now(), offset=0)
        trace.emit("speech_end")
        await ctl.settle()
        await ctl.stop()
        trace.emit("done")

    clock.run(main())
    return trace.events


@settings(max_examples=100, deadline=None)
@given(streams)
def test_every_cut_is_by_a_newcomer_sharing_a_resource(stream: list[tuple[float, str]]) -> None:
    events = _run(stream)
    problems = [p for p in check_trace(events, PROFILE) if not p.startswith(("I2", "I3", "I5"))]
    assert problems == []
    recs = {r.action_id: r for r in action_records(events)}
    for r in recs.values():
        if r.parent is not None:
            assert r.outcome in ("complete", "cancel"), r
            continue
        if r.source == "scenario":
            assert r.started and r.outcome in ("complete", "cancel"), r
        if r.outcome == "cancel" and r.by not in ("stop", "preempt"):
            cutter = recs[r.by or ""]
            assert cutter.parent is None and cutter.request_t == r.end_t
            assert set(cutter.resources) & set(r.resources), (r.action, cutter.action)
    # and the rule is complete: a newcomer leaves nothing running that shares a resource
    for r in recs.values():
        if r.parent is not None or r.start_t is None:
            continue
        for other in recs.values():
            if other is r or other.parent is not None or other.start_t is None:
                continue
            other_end = other.end_t if other.end_t is not None else float("inf")
            if other.start_t < r.start_t < other_end and set(other.resources) & set(r.resources):
                raise AssertionError(f"{other.action} still ran when {r.action} started")
