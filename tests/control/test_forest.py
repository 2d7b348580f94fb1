"""The forest on the simulated robot: the paper's conflicts, delays, failures, the trace."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest

from mentorguide.backends.sim import Fault
from mentorguide.clock import LoopClock
from mentorguide.control.agent import Run, new_run


def test_two_gestures_on_the_same_arm(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        first = h.req("anim:right_arm;wave;1")
        await h.at(0.5)
        second = h.req("anim:right_arm;show_space;1")
        await h.at(3.0)
        assert h.outcome(first)["event"] == "complete"
        ignored = h.outcome(second)
        assert (ignored["event"], ignored["reason"]) == ("ignore", first)
        assert h.problems() == []

    run(body)


def test_higher_priority_gesture_cancels_and_names_its_cause(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        pose = h.req("pose:right_arm;raised")
        await h.at(0.2)
        anim = h.req("anim:right_arm;wave;1")
        cancel = h.outcome(pose)
        assert (cancel["event"], cancel["by"]) == ("cancel", anim)
        assert h.of(anim, "start")[0]["t"] == pytest.approx(0.2)
        await h.at(3.0)
        assert h.problems() == []

    run(body)


def test_animation_using_the_head_during_eye_contact(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(3.1)  # head default delay 3 s: the eye-contact gaze shift is running
        (gaze,) = h.events("start", agent="head", source="default")
        nod = h.req("anim:head;nodding;2")
        assert h.outcome(gaze["action_id"])["by"] == nod
        assert h.of(nod, "start")
        await h.at(5.0)
        assert h.outcome(nod)["event"] == "complete"
        assert h.problems() == []

    run(body)


def test_delayed_request_starts_when_its_blocker_completes(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        wave = h.req("anim:right_arm;wave;1")  # 2.0 s
        await h.at(1.6)  # 80 %
        late = h.req("anim:right_arm;beckon;1")
        (delay,) = h.of(late, "delay")
        assert delay["waits_for"] == wave
        await h.at(2.5)
        assert h.of(late, "start")[0]["t"] == pytest.approx(2.0)
        assert h.problems() == []

    run(body)


def test_newer_delayed_request_supersedes_the_older(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        h.req("anim:right_arm;wave;1")
        await h.at(1.6)
        older = h.req("anim:right_arm;beckon;1")
        await h.at(1.7)
        newer = h.req("anim:right_arm;point_self;1")
        assert h.outcome(older)["reason"] == "superseded"
        await h.at(2.1)
        assert h.of(newer, "start")
        assert h.problems() == []

    run(body)


def test_override_priority_from_the_request(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        anim = h.req("anim:right_arm;wave;1")
        await h.at(0.2)
        pose = h.req("pose:right_arm;raised", priority=5)
        assert h.outcome(anim)["by"] == pose
        assert h.of(pose, "request")[0]["priority"] == 5

    run(body)


def test_request_carries_offset_and_planned_time(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        aid = h.req("facial:joy", offset=17, planned_t=1.25)
        (request,) = h.of(aid, "request")
        assert (request["offset"], request["planned_t"]) == (17, 1.25)
        assert request["action"] == "facial:joy"
        assert request["resources"] == ["brows", "eyes"]

    run(body)


def test_invalid_action_is_ignored_with_a_reason(make: Any, run: Any) -> None:
    async def body() -> None:
        from mentorguide.language.actions import Exh, Pose

        h = make()
        bad = h.dispatcher.request(Exh(exhibit="no_such_thing"))
        assert h.outcome(bad)["reason"].startswith("invalid")
        bad = h.dispatcher.request(Pose(agent="right_arm", name="moonwalk"))
        assert "moonwalk" in h.outcome(bad)["reason"]
        assert h.problems() == []

    run(body)


def test_failing_actuator_fails_that_action_only(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make(faults=[Fault("fail", match="right_arm", at=0.5, times=1)])
        bad = h.req("anim:right_arm;wave;1")
        good = h.req("anim:left_arm;wave;1")
        await h.at(2.5)
        failed = h.outcome(bad)
        assert failed["event"] == "fail" and "failed" in failed["reason"]
        assert h.outcome(good)["event"] == "complete"
        await h.at(12.0)  # right arm back to default after its 10 s quiet period
        assert h.events("start", agent="right_arm", source="default")
        assert h.problems() == []

    run(body)


def test_hanging_actuator_fails_by_timeout(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make(faults=[Fault("hang", match="head", times=1)])
        nod = h.req("anim:head;nodding;1")  # 0.8 s → deadline 0.8 × 2 + 1 = 2.6 s
        other = h.req("facial:joy")
        await h.at(3.0)
        failed = h.outcome(nod)
        assert failed["event"] == "fail" and "timeout" in failed["reason"]
        assert failed["t"] == pytest.approx(2.6)
        assert h.outcome(other)["event"] == "complete"
        await h.at(6.0)  # the head's default (3 s) comes back
        assert h.events("start", agent="head", source="default")
        assert h.problems() == []

    run(body)


def test_a_fault_added_after_the_start_still_meets_the_deadline(make: Any, run: Any) -> None:
    """No timer is armed for a motion sure to end on time: a fault that meets it at
    its first step (added in the same instant, after the start) arms the deadline then."""

    async def body() -> None:
        h = make()
        nod = h.req("anim:head;nodding;1")  # 0.8 s → deadline 0.8 × 2 + 1 = 2.6 s
        h.robot.faults.append(Fault("hang", match="head", times=1))
        await h.at(3.0)
        failed = h.outcome(nod)
        assert failed["event"] == "fail" and "timeout" in failed["reason"]
        assert failed["t"] == pytest.approx(2.6)
        assert h.problems() == []

    run(body)


def test_progress_is_traced_sparingly(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        aid = h.req("anim:right_arm;count_on_fingers;1")
        await h.at(4.0)
        marks = [e["progress"] for e in h.of(aid, "progress")]
        assert 1 <= len(marks) <= 4
        assert marks == sorted(marks)

    run(body)


def test_every_request_ends_once_and_composite_parts_name_their_parent(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        exh = h.req("exh:mentor1_robot")
        await h.at(0.3)
        h.req("anim:both_arms;clap;1")
        await h.at(6.0)
        await h.dispatcher.stop()
        parts = h.events("request", parent=exh)
        assert len(parts) == 3
        for e in h.events("request"):
            h.outcome(e["action_id"])
        assert h.problems() == []

    run(body)


def test_agent_lifecycle_end_is_called_exactly_once_per_begin(make: Any, run: Any) -> None:
    import random

    async def body() -> None:
        h = make(faults=[Fault("fail", match="head", at=0.5, times=2)])
        calls: dict[str, list[str]] = {}
        for agent in h.dispatcher.forest.agents.values():
            begin, end = agent.begin, agent.end

            def _begin(r: Any, begin: Any = begin) -> None:
                calls.setdefault(r.action_id, []).append("begin")
                begin(r)

            def _end(r: Any, outcome: Any, end: Any = end) -> None:
                calls.setdefault(r.action_id, []).append(outcome.value)
                end(r, outcome)

            agent.begin, agent.end = _begin, _end
        rng = random.Random(5)
        tags = [
            "anim:right_arm;wave;1",
            "anim:head;nodding;1",
            "pose:both_arms;open_arms",
            "anim:head_and_arms;bow;1",
            "exh:soft_gripper",
            "facial:joy",
            "look:listener",
        ]
        for _ in range(60):
            await h.at(h.clock.now() + rng.choice([0.1, 0.4, 1.0]))
            h.req(rng.choice(tags))
        await h.dispatcher.stop()
        for e in h.events("start"):
            seq = calls[e["action_id"]]
            assert seq[0] == "begin" and len(seq) == 2, (e, seq)
            assert seq[1] == h.outcome(e["action_id"])["event"]
        assert h.problems() == []

    run(body)


def test_actuator_ignoring_cancellation_still_fails_after_its_deadline(
    make: Any, run: Any, profile: Any
) -> None:
    import asyncio

    from mentorguide.backends.sim import SimRobot

    class DeafToAnims(SimRobot):
        async def perform(self, command: Any, on_progress: Any) -> None:
            if command.kind != "anim":
                return await super().perform(command, on_progress)
            try:
                await asyncio.sleep(1000.0)
            except asyncio.CancelledError:
                await asyncio.sleep(1000.0)  # swallows the deadline's cancel once

    async def body() -> None:
        h = make(robot=DeafToAnims(profile))
        nod = h.req("anim:head;nodding;1")  # deadline 2.6 s, backstop 1 s later
        joy = h.req("facial:joy")
        await h.at(4.0)
        failed = h.outcome(nod)
        assert failed["event"] == "fail" and "ignored the cancellation" in failed["reason"]
        assert failed["t"] == pytest.approx(3.6)
        assert h.outcome(joy)["event"] == "complete"
        await h.at(7.0)
        assert h.events("start", agent="head", source="default")
        for task in list(h.dispatcher.forest._tasks):
            task.cancel()

    run(body)


def test_interrupt_policy_never_delays_nor_ignores(profile: Any, tour: Any) -> None:
    from itertools import pairwise

    from mentorguide.backends.sim import SimRobot
    from mentorguide.clock import VirtualClock
    from mentorguide.control import check_trace
    from mentorguide.control.forest import AgentForest
    from mentorguide.control.policy import interrupt
    from mentorguide.language import parse_action
    from mentorguide.trace import Trace

    clock, trace = VirtualClock(), Trace()
    # (time, tag): each would be delayed or ignored by Algorithm 1
    script = [
        (0.0, "anim:right_arm;wave;1"),  # 2.0 s
        (1.6, "anim:right_arm;beckon;1"),  # 80 % of an equal priority: resolve delays
        (1.7, "anim:right_arm;point_self;1"),  # would supersede that delay
        (1.8, "pose:right_arm;raised"),  # lower tag priority: resolve ignores
        (1.9, "exh:soft_gripper"),  # needs the right arm, the head, the carriage
        (2.0, "look:listener"),  # cuts the composite through its head
    ]

    async def main() -> None:
        clock.start()
        trace.bind_clock(clock.now)
        forest = AgentForest(
            profile,
            SimRobot(profile),
            clock=clock,
            trace=trace,
            tour=tour,
            policy=interrupt,
            uniform_priority=0,  # one priority: no mirror delegation either
        )
        forest.set_stopped(False)
        ids = []
        for t, tag in script:
            await clock.sleep_until(t)
            ids.append(forest.request(parse_action(tag, profile)))
            assert all(a.pending is None for a in forest.agents.values())
        await forest.wait_until(lambda: not forest.alive)
        await forest.join()
        cancels = {e["action_id"]: e["by"] for e in trace.events if e["event"] == "cancel"}
        for older, newer in pairwise(ids):
            assert cancels[older] == newer
        assert not any(e["event"] in ("delay", "ignore", "delegate") for e in trace.events)
        assert not any("priority" in e for e in trace.events)
        assert [p for p in check_trace(trace.events, profile) if p[:2] not in ("I2", "I5")] == []

    clock.run(main())


def test_rule2_delayed_action_is_handled_again_when_its_blocker_fails(make: Any, run: Any) -> None:
    from mentorguide.backends.sim import Fault

    async def body() -> None:
        h = make(faults=[Fault("fail", match="right_arm", at=0.9, times=1)])
        wave = h.req("anim:right_arm;wave;1")  # 2 s, fails at 90 %
        await h.at(1.6)
        late = h.req("anim:right_arm;beckon;1")
        assert h.of(late, "delay")
        await h.at(2.5)
        failed = h.outcome(wave)
        assert failed["event"] == "fail"
        (start,) = h.of(late, "start")
        assert start["t"] == failed["t"]
        assert h.problems() == []

    run(body)


def test_rule5_cancelled_actions_are_not_resumed(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        wave = h.req("anim:right_arm;show_space;1")
        await h.at(0.5)
        pose = h.req("pose:right_arm;raised", priority=5)  # 1 s, cancels the gesture
        assert h.outcome(wave)["by"] == pose
        await h.at(9.0)
        assert len(h.of(wave, "start")) == 1
        again = [
            e
            for e in h.events("start", agent="right_arm")
            if e["action"] == "anim:right_arm;show_space;1"
        ]
        assert len(again) == 1
        assert h.problems() == []

    run(body)


def test_trace_every_event_carries_the_common_keys(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        h.req("anim:right_arm;wave;1", offset=3, planned_t=0.0)
        h.req("exh:quadruped_robot", offset=9, planned_t=0.0)
        await h.at(0.3)
        h.req("anim:left_arm;wave;1")
        await h.at(40.0)
        await h.dispatcher.stop()
        keys = {"t", "event", "agent", "action_id", "action", "priority", "resources", "source"}
        for e in h.trace.events:
            assert keys <= e.keys(), e
            assert e["source"] in ("scenario", "default", "background", "stop")
            assert e["resources"] == sorted(e["resources"])
        for e in h.events("cancel"):
            assert e["by"]
        for e in h.events("delay"):
            assert e["waits_for"]
        assert h.problems() == []

    run(body)


def test_rule2_newest_delayed_gesture_supersedes_whatever_it_waits_behind(
    make: Any, run: Any
) -> None:
    async def body() -> None:
        h = make()
        pose = h.req("pose:right_arm;raised")  # 1 s, priority 2
        await h.at(0.8)
        older = h.req("anim:right_arm;wave;1")  # priority 3: delayed behind the pose
        await h.at(0.9)
        newer = h.req("anim:right_arm;beckon;1")
        assert h.outcome(older)["reason"] == "superseded"
        (delay,) = h.of(newer, "delay")
        assert delay["waits_for"] == pose
        await h.at(1.5)
        assert h.of(newer, "start")[0]["t"] == pytest.approx(1.0)
        assert h.problems() == []

    run(body)


def test_rule2_a_newer_exh_that_executes_supersedes_the_delayed_one(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        h.req("anim:right_arm;wave;1")  # 2.0 s
        left = h.req("anim:left_arm;count_on_fingers;1")  # 3.0 s: no mirror arm is free
        await h.at(1.6)
        older = h.req("exh:soft_gripper")  # right side: waits for the wave (80 %)
        assert h.of(older, "delay")
        newer = h.req("exh:quadruped_robot")  # left side: the left gesture is at 53 %
        assert h.outcome(older)["reason"] == "superseded"
        assert h.outcome(left)["by"] == newer
        assert h.of(newer, "start")[0]["t"] == pytest.approx(1.6)
        await h.at(6.0)
        assert h.outcome(newer)["event"] == "complete"
        assert h.problems() == []

    run(body)


def test_timeout_of_a_composite_part_fails_that_part_and_its_composite_only(
    make: Any, run: Any
) -> None:
    async def body() -> None:
        h = make(faults=[Fault("hang", match="point", times=1)])
        exh = h.req("exh:soft_gripper")  # point: 2.5 s → deadline 2.5 × 2 + 1 = 6 s
        joy = h.req("facial:joy")
        await h.at(7.0)
        (point,) = h.events("request", parent=exh, agent="right_arm")
        failed = h.outcome(point["action_id"])
        assert failed["event"] == "fail" and "timeout" in failed["reason"]
        assert failed["t"] == pytest.approx(6.0)
        for part in h.events("request", parent=exh):
            if part["agent"] != "right_arm":
                assert h.outcome(part["action_id"])["event"] == "complete"
        assert h.outcome(exh)["event"] == "fail"
        assert h.outcome(joy)["event"] == "complete"
        assert h.problems() == []

    run(body)


class _LoadedClock(LoopClock):
    """Real time under load: every read of the clock is 10 µs later than the one before."""

    def __init__(self) -> None:
        super().__init__()
        self.reads = 0

    def now(self) -> float:
        self.reads += 1
        return super().now() + self.reads * 1e-5


def test_under_load_a_decision_is_stamped_once_cancels_before_the_start(
    profile: Any, tour: Any
) -> None:
    """Issue 10: a start was stamped before the cancel of the action it pre-empted."""
    from mentorguide.backends.sim import SimRobot
    from mentorguide.clock import VirtualClock
    from mentorguide.control import check_trace
    from mentorguide.control.forest import AgentForest
    from mentorguide.language import parse_action
    from mentorguide.trace import Trace

    clock, trace = _LoadedClock(), Trace()

    async def main() -> None:
        clock.start()
        trace.bind_clock(clock.now)
        forest = AgentForest(profile, SimRobot(profile), clock=clock, trace=trace, tour=tour)
        forest.set_stopped(False)
        forest.request(parse_action("pose:right_arm;raised", profile))
        forest.request(parse_action("pose:left_arm;raised", profile))
        await clock.sleep(0.2)
        forest.request(parse_action("anim:both_arms;clap;1", profile))  # cancels both poses
        await clock.sleep(0.5)
        forest.request(parse_action("exh:soft_gripper", profile))  # cancels the clap
        await clock.sleep(0.2)
        await forest.halt("stop")

    VirtualClock().run(main())
    events = trace.events
    assert check_trace(events, profile) == []
    for cause in ("a3", "a4"):
        decision = [
            e
            for e in events
            if (e.get("action_id") == cause and e["event"] in ("request", "start"))
            or (e["event"] == "cancel" and e.get("by") == cause)
        ]
        kinds = [e["event"] for e in decision]
        assert kinds[0] == "request" and "cancel" in kinds
        assert kinds.index("start") > max(i for i, k in enumerate(kinds) if k == "cancel")
        stamps = {e["t"] for e in decision if e["event"] in ("request", "cancel", "start")}
        assert len(stamps) == 1, f"{cause}: one clock read per decision, got {decision}"


@pytest.mark.timeout(20)
def test_join_returns_once_every_task_has_finished(make: Any, run: Any) -> None:
    # Regression (CPython 3.12+): gather() over tasks that are already done returns
    # without yielding, so a join that looped `while tasks: gather(tasks)` spun forever
    # at 100 % CPU before the done-callbacks emptied the set. pytest-timeout's signal
    # fails this test instead of hanging the run.
    async def body() -> None:
        h = make()
        wave = h.req("anim:right_arm;wave;1")
        nod = h.req("anim:head;nodding;1")
        await h.at(2.5)
        assert h.outcome(wave)["event"] == "complete"
        assert h.outcome(nod)["event"] == "complete"
        forest = h.dispatcher.forest
        assert await forest.join(timeout=5.0) is True
        await h.dispatcher.stop()
        assert await forest.join(timeout=5.0) is True
        assert all(task.done() for task in forest._tasks)

    run(body)


def test_start_records_the_targets_chosen_at_run_time(make: Any, run: Any) -> None:
    """SPEC §7: look and point record the point, turn the heading, a listener look whom."""

    async def body() -> None:
        h = make()
        listener = h.req("look:listener")
        await h.at(1.0)
        turn = h.req("turn:audience")
        await h.at(5.0)
        exh = h.req("exh:soft_gripper")
        await h.at(9.0)
        point = next(
            e["action_id"] for e in h.events("start", parent=exh) if "point" in e["action"]
        )
        start = h.of(listener, "start")[0]
        person = start["person"]
        assert isinstance(person, int) and 0 <= person < len(h.tour.audience)
        assert start["target"] == list(h.tour.audience[person])
        assert h.of(turn, "start")[0]["heading"] == pytest.approx(
            h.tour.bearing_deg(h.tour.audience_centre), abs=1e-3
        )
        exhibit = h.tour.exhibit("soft_gripper")
        assert exhibit is not None
        assert h.of(point, "start")[0]["target"] == list(exhibit.position)
        assert "person" not in h.of(point, "start")[0]

    run(body)


def test_two_seeds_look_at_different_listeners_in_the_trace(make: Any, run: Any) -> None:
    async def body() -> list[int]:
        seen: list[int] = []
        for seed in range(6):
            h = make(seed=seed)
            aid = h.req("look:listener")
            await h.at(h.clock.now() + 1.0)
            seen.append(h.of(aid, "start")[0]["person"])
        return seen

    assert len(set(run(body))) > 1


def test_new_run_is_the_dataclass_run() -> None:
    """The forest builds its runs without the dataclass ``__init__``: every field set, to
    what ``Run(...)`` sets it, with lists of its own."""
    args: dict[str, Any] = {
        "action_id": "a1",
        "agent": "head",
        "priority": 3,
        "resources": frozenset({"head"}),
        "source": "scenario",
        "parent": "a0",
        "action": None,
        "tag": "pose:head;up",
        "trace_resources": ["head"],
        "override_duration": 1.5,
        "from_parent": True,
    }
    fast, slow = new_run(**args), Run(duration=0.0, **args)
    for f in dataclasses.fields(Run):
        assert getattr(fast, f.name) == getattr(slow, f.name), f.name
    assert fast.parts is not new_run(**args).parts and fast.parts is not fast.waiting


def test_the_forest_keeps_its_attributes_inline(make: Any, run: Any) -> None:
    """CPython 3.11 keeps at most 30 attributes of an instance inline; one with more gets a
    dict of its own, and every ``self.method()`` call on it is then looked up unspecialized
    (a decision makes a dozen): the objects a decision calls stay within that."""

    async def body() -> None:
        h = make()
        h.req("exh:quadruped_robot")
        h.req("facial:joy")
        await h.at(6.0)
        d = h.dispatcher
        for obj in (d, d.forest, d.defaults, d.forest.builder, *d.forest.agents.values()):
            assert len(vars(obj)) <= 30, type(obj).__name__

    run(body)
