"""A robot lost mid-scenario: the run ends ``robot_lost`` at once, and the robot comes back.

A robot process can die or drop off the network while the guide speaks. The player
watches the backend (a ``RobotLiveness``): when the robot is gone, speech stops, every
action is cancelled, ``done`` is recorded with reason ``robot_lost`` and ``RobotLost``
is raised, so the caller decides what comes next (the CLI exits 3; a tour waits for the
robot with ``wait_alive``). Here the simulated robot is lost for 5 s, 4 s into its
scenario, in virtual time.
"""

from __future__ import annotations

import asyncio

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import VirtualClock
from mentorguide.errors import RobotLost
from mentorguide.language import parse
from mentorguide.player import default_tour
from mentorguide.player.session import play_on
from mentorguide.profile import load_profile
from mentorguide.trace import Trace

SCENARIO = (
    "<anim:right_arm;wave;1> Welcome to the robotics lab! <exh:soft_gripper> This gripper "
    "is made of silicone, <anim:both_arms;open_palms;1> soft enough to hold a raw egg, "
    "<facial:joy> and strong enough to lift a bottle of water."
)


async def main() -> None:
    profile, tour = load_profile("mentor1"), default_tour()
    robot = SimRobot(profile)
    loop = asyncio.get_running_loop()
    robot.lose(at=loop.time() + 4.0, seconds=5.0)
    trace = Trace()
    try:
        await play_on(
            robot, parse(SCENARIO, profile, tour), profile=profile, tour=tour, trace=trace
        )
    except RobotLost as exc:
        done = trace.events[-1]
        print(f"run ended at t = {done['t']:.2f} s, reason {done['reason']!r}: {exc}")
    t0 = loop.time()
    back = await robot.wait_alive(timeout=30.0)
    print(f"robot back: {back}, after {loop.time() - t0:.1f} s of waiting")


if __name__ == "__main__":
    VirtualClock().run(main())
