"""The baseline system: a new action interrupts every running action sharing a resource."""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any

import pytest

from mentorguide.backends.sim import Fault, SimRobot
from mentorguide.clock import VirtualClock
from mentorguide.control import check_trace
from mentorguide.experiment.baseline import BaselineController
from mentorguide.language import parse_action
from mentorguide.profile import Profile
from mentorguide.protocols import Controller
from mentorguide.tour import Corpus, Tour
from mentorguide.trace import Trace, TraceEvent


def _play(
    profile: Profile,
    tour: Tour,
    script: Callable[[BaselineController, VirtualClock], Awaitable[None]],
    *,
    faults: tuple[Fault, ...] = (),
) -> tuple[list[TraceEvent], SimRobot]:
    clock = VirtualClock()
    trace = Trace()
    robot = SimRobot(profile, faults=faults)

    async def main() -> None:
        clock.start()
        trace.bind_clock(clock.now)
        ctl = BaselineController(profile, robot, clock=clock, trace=trace, tour=tour, seed=1)
        await script(ctl, clock)

    clock.run(main())
    return trace.events, robot


def _of(events: list[TraceEvent], kind: str, **match: Any) -> list[TraceEvent]:
    return [
        e for e in events if e["event"] == kind and all(e.get(k) == v for k, v in match.items())
    ]


def _ok(events: list[TraceEvent], profile: Profile) -> list[str]:
    return [p for p in check_trace(events, profile) if not p.startswith(("I2", "I3", "I5"))]


def test_is_a_controller(profile: Profile) -> None:
    ctl = BaselineController(profile, SimRobot(profile), clock=VirtualClock(), trace=Trace())
    assert isinstance(ctl, Controller)


def test_two_gestures_on_one_arm_the_newer_interrupts(profile: Profile, corpus: Corpus) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        first = ctl.request(parse_action("anim:right_arm;show_space;1"))
        await clock.sleep(2.0)  # 80 % done: the forest would delay; the baseline cuts
        second = ctl.request(parse_action("anim:right_arm;wave;1"))
        assert (first, second) == ("a1", "a2")
        await ctl.settle()
        await ctl.stop()

    events, robot = _play(profile, corpus.tour, script)
    cancel = _of(events, "cancel", action_id="a1")
    assert len(cancel) == 1 and cancel[0]["by"] == "a2" and cancel[0]["t"] == pytest.approx(2.0)
    assert _of(events, "complete", action_id="a2")[0]["t"] == pytest.approx(4.0)
    assert robot.overlaps == []
    assert _ok(events, profile) == []


def test_actions_on_other_resources_run_alongside(profile: Profile, corpus: Corpus) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("anim:right_arm;wave;1"))
        ctl.request(parse_action("facial:joy"))
        ctl.request(parse_action("anim:head;nodding;1"))
        ctl.request(parse_action("pose:left_arm;raised"))
        await ctl.settle()

    events, _ = _play(profile, corpus.tour, script)
    assert _of(events, "cancel") == []
    assert len(_of(events, "complete")) == 4


def test_a_parent_agent_interrupts_both_arms(profile: Profile, corpus: Corpus) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("anim:right_arm;wave;1"))
        ctl.request(parse_action("pose:left_arm;raised"))
        ctl.request(parse_action("facial:sad"))
        await clock.sleep(0.5)
        ctl.request(parse_action("pose:both_arms;neutral"))
        await ctl.settle()

    events, _ = _play(profile, corpus.tour, script)
    assert {e["action_id"]: e["by"] for e in _of(events, "cancel")} == {"a1": "a4", "a2": "a4"}
    assert _of(events, "complete", action_id="a3")  # the face was not touched
    assert _of(events, "request", action_id="a4")[0]["resources"] == ["left_arm", "right_arm"]


def test_no_priorities_an_emotion_reset_cuts_a_new_emotion(
    profile: Profile, corpus: Corpus
) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("facial:joy"))
        await clock.sleep(0.1)
        ctl.request(parse_action("brows:neutral"))
        await ctl.settle()

    events, _ = _play(profile, corpus.tour, script)
    assert _of(events, "cancel", action_id="a1")[0]["by"] == "a2"
    assert all("priority" not in e for e in events if "action_id" in e)


def test_exhibit_composite_is_one_action_and_is_interrupted_whole(
    profile: Profile, corpus: Corpus
) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("exh:soft_gripper"))
        await clock.sleep(0.1)
        ctl.request(parse_action("facial:joy"))  # other tree: no conflict
        await clock.sleep(1.4)  # the turn part has finished; the composite still holds
        ctl.request(parse_action("turn:audience"))
        await ctl.settle()

    events, _ = _play(profile, corpus.tour, script)
    parts = _of(events, "request", parent="a1")
    assert [e["action"].split(":")[0] for e in parts] == ["turn", "look", "point"]
    assert parts[2]["agent"] == "right_arm"  # soft_gripper is on the right (y < 0)
    assert set(_of(events, "request", action_id="a1")[0]["resources"]) == {
        "carriage",
        "head",
        "right_arm",
    }
    cancelled = {e["action_id"]: e["by"] for e in _of(events, "cancel")}
    turn_id = _of(events, "request", action="turn:audience")[0]["action_id"]
    point_id = parts[2]["action_id"]
    assert cancelled == {"a1": turn_id, point_id: turn_id}
    assert _of(events, "complete", action_id=parts[0]["action_id"])  # the turn part had ended
    assert _ok(events, profile) == []


def test_no_defaults_and_no_background(profile: Profile, corpus: Corpus) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("anim:right_arm;wave;1"))
        await clock.sleep(60.0)
        await ctl.stop()

    events, _ = _play(profile, corpus.tour, script)
    sources = {e["source"] for e in _of(events, "start")}
    assert sources == {"scenario", "stop"}
    assert [e["t"] for e in _of(events, "start", source="scenario")] == [0.0]


def test_stopped_before_activate_ignores(profile: Profile, corpus: Corpus) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.request(parse_action("facial:joy"))

    events, _ = _play(profile, corpus.tour, script)
    assert _of(events, "ignore", action_id="a1")[0]["reason"] == "stopped"


def test_stop_sends_limbs_to_their_safe_poses(profile: Profile, corpus: Corpus) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("pose:right_arm;raised"))
        ctl.request(parse_action("anim:head;look_around;1"))
        await clock.sleep(0.5)
        await ctl.stop()
        assert not ctl.running
        ctl.request(parse_action("facial:joy"))  # after stop: ignored

    events, robot = _play(profile, corpus.tour, script)
    assert {e["action_id"]: e["by"] for e in _of(events, "cancel")} == {"a1": "stop", "a2": "stop"}
    safe = {e["action"] for e in _of(events, "complete", source="stop")}
    assert safe == {a.safe_action for a in profile.agents if a.safe_action is not None}
    assert {"pose:head;neutral", "turn:audience", "facial:neutral"} <= safe
    assert robot.state.poses["right_arm"] == "neutral"
    assert _of(events, "ignore")[-1]["reason"] == "stopped"
    assert _ok(events, profile) == []


def test_preempt_cancels_by_preempt(profile: Profile, corpus: Corpus) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("exh:mentor1_robot"))
        await clock.sleep(0.3)
        await ctl.preempt()

    events, _ = _play(profile, corpus.tour, script)
    assert {e["by"] for e in _of(events, "cancel")} == {"preempt"}
    assert len(_of(events, "cancel")) == 4  # the composite and its three parts


def test_failing_and_silent_actuators_fail_their_action_only(
    profile: Profile, corpus: Corpus
) -> None:
    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(parse_action("anim:right_arm;wave;1"))
        ctl.request(parse_action("anim:head;nodding;1"))
        ctl.request(parse_action("facial:joy"))
        await ctl.settle()

    faults = (Fault("fail", match="right_arm", at=0.5), Fault("hang", match="head"))
    events, _ = _play(profile, corpus.tour, script, faults=faults)
    fails = {e["action_id"]: e["reason"] for e in _of(events, "fail")}
    assert set(fails) == {"a1", "a2"}
    assert "actuator failed" in fails["a1"] and "timeout" in fails["a2"]
    assert _of(events, "fail", action_id="a2")[0]["t"] == pytest.approx(0.8 * 2 + 1)
    assert _of(events, "complete", action_id="a3")


def test_an_unknown_exhibit_is_ignored_as_invalid(profile: Profile, corpus: Corpus) -> None:
    from mentorguide.language import Exh

    async def script(ctl: BaselineController, clock: VirtualClock) -> None:
        ctl.activate()
        ctl.request(Exh(exhibit="nowhere"))

    events, _ = _play(profile, corpus.tour, script)
    ignore = _of(events, "ignore", action_id="a1")
    assert (
        ignore and ignore[0]["reason"].startswith("invalid:") and "nowhere" in ignore[0]["reason"]
    )
