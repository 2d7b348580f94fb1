"""The Controller protocol: activate, request, settle, stop (safe poses), preempt."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest

from mentorguide.control import Dispatcher
from mentorguide.protocols import Controller


def test_dispatcher_is_a_controller(make: Any, run: Any) -> None:
    async def body() -> None:
        assert isinstance(make().dispatcher, Dispatcher)
        assert isinstance(make().dispatcher, Controller)

    run(body)


def test_settle_waits_for_scenario_actions_only(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        h.req("anim:right_arm;count_on_fingers;2")  # 6 s
        await h.at(1.0)
        await h.dispatcher.settle()
        assert h.clock.now() == 6.0
        await h.at(40.0)  # background running now
        t = h.clock.now()
        await h.dispatcher.settle()
        assert h.clock.now() == t

    run(body)


def test_stop_sends_limbs_to_safe_pose_and_stops_agents(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        anim = h.req("anim:right_arm;wave;1")
        await h.at(0.5)
        await h.dispatcher.stop()
        assert h.outcome(anim)["by"] == "stop"
        safe = {e["action"] for e in h.events("complete", source="stop")}
        assert safe == {
            "pose:right_arm;neutral",
            "pose:left_arm;neutral",
            "pose:head;neutral",
            "turn:audience",
            "facial:neutral",
            "brows:neutral",
            "eyes:neutral",
        }
        assert all(e["priority"] == 100 for e in h.events("start", source="stop"))
        assert h.robot.state.poses["right_arm"] == "neutral"
        late = h.req("facial:joy")
        assert h.outcome(late)["reason"] == "stopped"
        await h.at(60.0)
        assert not [e for e in h.events("start") if e["t"] > 2.0]  # no defaults after stop
        assert h.problems() == []

    run(body)


def test_preempt_cancels_everything_at_once(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        a = h.req("anim:right_arm;wave;1")
        b = h.req("exh:quadruped_robot")
        c = h.req("facial:joy")
        await h.at(0.1)
        await h.dispatcher.preempt()
        for aid in (a, b, c):
            cancel = h.outcome(aid)
            assert (cancel["event"], cancel["by"], cancel["t"]) == ("cancel", "preempt", 0.1)
        assert len(h.events("cancel", by="preempt")) == 6  # three actions and exh's three parts
        assert h.problems() == []

    run(body)


def test_dispatcher_can_run_a_second_scenario_after_stop(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        h.req("anim:right_arm;wave;1")
        await h.dispatcher.settle()
        await h.dispatcher.stop()
        h.trace.emit("speech_start", t=h.clock.now())
        h.dispatcher.activate()
        again = h.req("anim:right_arm;wave;1")
        await asyncio.sleep(2.5)
        assert h.outcome(again)["event"] == "complete"
        assert h.problems() == []

    run(body)


TWO_ARMS = """
[robot]
name = "two-arms"

[tags.pose]
priority = 2
duration = 0.8

[tags.anim]
priority = 3

[[agent]]
name = "arms"
poses = ["rest"]

[[agent]]
name = "left"
parent = "arms"
resources = ["left"]
poses = ["rest", "up"]
animations = { wave = 1.5 }
default = "pose:left;rest"
default_delay = 4.0
safe_pose = "rest"

[[agent]]
name = "right"
parent = "arms"
resources = ["right"]
poses = ["rest", "up"]
animations = { wave = 1.5 }
safe_pose = "rest"
"""


def test_another_robot_is_a_profile(make: Any, run: Any) -> None:
    import tomllib

    from mentorguide.profile import profile_from_dict

    robot = profile_from_dict(tomllib.loads(TWO_ARMS), source="docs/control.md")

    async def body() -> None:
        h = make(prof=robot)
        both = h.req("pose:arms;rest")
        await h.at(0.1)
        wave = h.req("anim:left;wave;1")
        assert h.outcome(both)["by"] == wave
        await h.at(6.0)
        (default,) = h.events("start", agent="left", source="default")
        assert default["t"] == 5.6  # 1.5 s wave ends at 1.6, then 4 s of quiet
        await h.dispatcher.stop()
        assert {e["action"] for e in h.events("complete", source="stop")} == {
            "pose:left;rest",
            "pose:right;rest",
        }
        assert h.problems() == []

    run(body)


def test_safe_pose_counts_as_default_in_place_for_the_next_scenario(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        h.req("pose:right_arm;raised")
        await h.at(2.0)
        await h.dispatcher.stop()  # right arm → neutral, its default
        h.dispatcher.activate()
        await h.at(30.0)
        assert not h.events("start", agent="right_arm", source="default")
        assert h.events("start", agent="head", source="default")  # eye contact is re-sent

    run(body)


class _Deaf:
    """An actuator that ignores the first cancellation of every command (a broken backend)."""

    async def perform(self, command: Any, on_progress: Any) -> None:
        try:
            await asyncio.sleep(1000.0)
        except asyncio.CancelledError:
            await asyncio.sleep(1000.0)  # deaf once; a second cancel gets through

    async def aclose(self) -> None:
        return None


def test_stop_is_bounded_by_a_backend_that_ignores_cancel(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make(robot=_Deaf())
        h.req("anim:right_arm;wave;1")
        await h.at(0.5)
        stopper = asyncio.ensure_future(h.dispatcher.stop())
        await asyncio.wait([stopper], timeout=60.0)
        assert stopper.done()
        assert h.events("cancel", by="stop")
        assert {e["action"] for e in h.events("fail", source="stop")} == {
            a.safe_action for a in h.profile.agents if a.safe_action is not None
        }
        for task in list(h.dispatcher.forest._tasks):
            task.cancel()

    run(body)


def test_end_settle_waits_for_a_delayed_scenario_action(make: Any, run: Any) -> None:
    """ "every agent idle, in default or in background": a delayed (pending) scenario
    action is none of these."""

    async def body() -> None:
        h = make()
        h.req("anim:right_arm;wave;1")
        await h.at(1.8)
        late = h.req("anim:right_arm;beckon;1")  # delayed to 2.0, runs 2.0 s
        await h.dispatcher.settle()
        assert h.clock.now() == pytest.approx(4.0)
        assert h.outcome(late)["event"] == "complete"

    run(body)


def test_end_stop_cancels_defaults_and_background_naming_stop(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(29.5)  # left arm background running (from 29 s)
        (bg,) = h.events("start", agent="left_arm", source="background")
        await h.dispatcher.stop()
        assert h.outcome(bg["action_id"])["by"] == "stop"
        assert h.problems() == []

    run(body)
