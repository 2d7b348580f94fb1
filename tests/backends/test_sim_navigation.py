"""The simulated base (SPEC §10): turn, drive, turn at the tour's speeds; cancel; faults; loss."""

from __future__ import annotations

import asyncio
import math

import pytest

from mentorguide.backends.sim import NavFault, SimRobot
from mentorguide.clock import VirtualClock
from mentorguide.errors import BackendUnavailable, NavigationFailed
from mentorguide.profile import Profile
from mentorguide.protocols import Command, Navigator


def test_turn_drive_turn_takes_distance_over_speed_plus_turns(profile: Profile) -> None:
    robot = SimRobot(profile, base_speed=0.5, base_turn_rate=90.0)
    assert isinstance(robot, Navigator)
    progress: list[float] = []

    async def main() -> tuple[float, tuple[float, float, float]]:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        pose = await robot.navigate(0.0, 2.0, 180.0, progress.append)
        return loop.time() - t0, pose

    took, pose = VirtualClock().run(main())
    # turn 90° left (1 s), drive 2 m (4 s), turn another 90° (1 s)
    assert took == pytest.approx(6.0, abs=1e-6)
    assert pose == pytest.approx((0.0, 2.0, 180.0))
    assert robot.state.base == pose
    assert progress == sorted(progress) and progress[-1] == 1.0
    assert robot.nav_log[0].outcome == "complete"


def test_tour_speeds_override_the_robot_defaults(profile: Profile) -> None:
    robot = SimRobot(profile)

    async def main() -> float:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        await robot.navigate(3.0, 0.0, 0.0, lambda f: None, speed=1.5, turn_rate=30.0)
        return loop.time() - t0

    assert VirtualClock().run(main()) == pytest.approx(2.0)


def test_cancel_halts_the_base_where_it_is(profile: Profile) -> None:
    robot = SimRobot(profile, base_speed=1.0)

    async def main() -> None:
        task = asyncio.create_task(robot.navigate(4.0, 0.0, 0.0, lambda f: None))
        await asyncio.sleep(1.5)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    VirtualClock().run(main())
    x, y, _ = robot.state.base
    assert x == pytest.approx(1.5, abs=0.01) and y == 0.0
    assert robot.nav_log[0].outcome == "cancelled"


def test_nav_faults_fail_matching_goals_times_limited(profile: Profile) -> None:
    robot = SimRobot(profile, nav_faults=[NavFault(goal=(2.0, 0.0), times=1, at=0.5)])

    async def main() -> None:
        with pytest.raises(NavigationFailed, match=r"failed at 5\d%") as info:
            await robot.navigate(2.0, 0.0, 0.0, lambda f: None)
        assert info.value.pose is not None and 0.9 < info.value.pose[0] < 1.2
        await robot.navigate(2.0, 0.0, 0.0, lambda f: None)  # once only
        await robot.navigate(0.0, 0.0, 0.0, lambda f: None)  # another goal never

    VirtualClock().run(main())
    assert [e.outcome for e in robot.nav_log] == ["failed", "complete", "complete"]


def test_a_lost_robot_refuses_commands_and_moves_then_comes_back(profile: Profile) -> None:
    robot = SimRobot(profile)
    command = Command("a1", "right_arm", "anim", "wave", duration=2.0, resources=("right_arm",))

    async def main() -> None:
        loop = asyncio.get_running_loop()
        robot.lose(loop.time() + 1.0, 3.0)
        with pytest.raises(BackendUnavailable, match="not reachable"):
            await robot.perform(command, lambda f: None)  # lost 1 s into the wave
        assert loop.time() == pytest.approx(1.0, abs=1e-6)
        assert not robot.available
        with pytest.raises(BackendUnavailable):
            await robot.navigate(1.0, 0.0, 0.0, lambda f: None)
        await asyncio.sleep(3.0)
        assert robot.available
        await robot.perform(command, lambda f: None)

    VirtualClock().run(main())
    assert [e.outcome for e in robot.log] == ["failed", "complete"]
    assert math.isclose(robot.state.base[0], 0.0)
