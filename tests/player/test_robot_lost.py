"""A robot lost mid-scenario (SPEC §12): speech stops, ``done`` says ``robot_lost``, and
:class:`RobotLost` reaches the caller — in virtual time on the simulated robot."""

from __future__ import annotations

import asyncio

import pytest

from mentorguide.backends import robot_liveness
from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher
from mentorguide.errors import RobotLost
from mentorguide.language import parse
from mentorguide.player import Player
from mentorguide.player.session import play_on
from mentorguide.player.speech import TimingModel
from mentorguide.profile import Profile
from mentorguide.protocols import RobotLiveness
from mentorguide.tour import Corpus
from mentorguide.trace import Trace


def _scenario(profile: Profile, corpus: Corpus) -> object:
    entry = corpus.get("soft_gripper")
    assert entry.scenario is not None
    return parse(entry.scenario, profile, corpus.tour)


def test_a_lost_robot_ends_the_run_robot_lost_within_a_tick(
    profile: Profile, corpus: Corpus
) -> None:
    scenario = _scenario(profile, corpus)
    trace = Trace()
    robot = SimRobot(profile)
    assert robot_liveness(robot) is robot and isinstance(robot, RobotLiveness)

    async def main() -> float:
        loop = asyncio.get_running_loop()
        lost_at = loop.time() + 10.0
        robot.lose(lost_at, 1000.0)
        with pytest.raises(RobotLost, match="not reachable"):
            await play_on(robot, scenario, profile=profile, tour=corpus.tour, trace=trace)  # type: ignore[arg-type]
        return loop.time() - lost_at

    after = VirtualClock().run(main())
    events = trace.events
    done = events[-1]
    assert done["event"] == "done" and done["reason"] == "robot_lost"
    assert after < 1.0  # not played on for the rest of a 60 s scenario
    assert not [e for e in events if e["event"] == "speech_end"]  # speech was stopped
    marks = [e["t"] for e in events if e["event"] == "speech_mark"]
    assert marks and max(marks) <= done["t"] and done["t"] < 11.0
    # every action ended: the lost robot's commands fail, nothing is left running
    requested = {e["action_id"] for e in events if e["event"] == "request"}
    ended = {
        e["action_id"]
        for e in events
        if e["event"] in ("ignore", "complete", "cancel", "fail") and "action_id" in e
    }
    assert requested == ended


def test_a_player_without_a_robot_to_watch_plays_on(profile: Profile, corpus: Corpus) -> None:
    """The watcher is what ends the run: without it the same loss only fails actions."""
    scenario = _scenario(profile, corpus)
    trace = Trace()

    async def main() -> None:
        robot = SimRobot(profile)
        robot.lose(asyncio.get_running_loop().time() + 10.0, 1000.0)
        c = LoopClock()
        d = Dispatcher(profile, robot, clock=c, trace=trace, tour=corpus.tour)
        await Player(d, TimingModel(c), clock=c, trace=trace).play(scenario)  # type: ignore[arg-type]

    VirtualClock().run(main())
    assert trace.events[-1]["event"] == "done" and "reason" not in trace.events[-1]
    assert [e for e in trace.events if e["event"] == "speech_end"]


def test_the_sim_robot_says_when_it_is_lost_and_back(profile: Profile) -> None:
    robot = SimRobot(profile)

    async def main() -> tuple[float, float, bool, bool]:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        waiter = asyncio.create_task(robot.wait_lost())
        await asyncio.sleep(1.0)
        robot.lose(t0 + 2.0, 5.0)  # scheduled while wait_lost already waits
        await waiter
        lost = loop.time() - t0
        assert not robot.alive
        early = await robot.wait_alive(1.0)  # not back within 1 s
        back = await robot.wait_alive(30.0)
        return lost, loop.time() - t0, early, back

    lost, back_at, early, back = VirtualClock().run(main())
    assert lost == pytest.approx(2.0, abs=1e-6)
    assert not early and back
    assert back_at == pytest.approx(7.0, abs=1e-6)


def test_a_robot_lost_during_the_safe_pose_move_of_a_preempt(
    profile: Profile, corpus: Corpus
) -> None:
    """The loss wins over the preemption it interrupts, and the playing task is left
    uncancelled (the caller goes on: a tour waits for the robot)."""
    scenario = _scenario(profile, corpus)
    trace = Trace()

    async def main() -> int:
        loop = asyncio.get_running_loop()
        robot = SimRobot(profile)
        c = LoopClock()
        d = Dispatcher(profile, robot, clock=c, trace=trace, tour=corpus.tour)
        player = Player(d, TimingModel(c), clock=c, trace=trace, robot=robot)

        async def body() -> int:
            with pytest.raises(RobotLost):
                await player.play(scenario)  # type: ignore[arg-type]
            task = asyncio.current_task()
            assert task is not None
            await asyncio.sleep(0.1)  # still usable: no cancel left pending
            return task.cancelling()

        playing = asyncio.create_task(body())
        await asyncio.sleep(3.0)
        robot.lose(loop.time() + 0.3, 100.0)  # during the stop's 1 s safe-pose moves
        await player.preempt()
        return await playing

    assert VirtualClock().run(main()) == 0
    assert trace.events[-1]["event"] == "done" and trace.events[-1]["reason"] == "robot_lost"
