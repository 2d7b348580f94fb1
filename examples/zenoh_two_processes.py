"""Two processes over Zenoh: a simulated robot serves, this script plays a scenario on it.

Starts ``mentorguide sim-robot --zenoh`` on a free loopback port, connects to it with
``open_backend("zenoh", ...)``, watches the trace it publishes live (as a second
process would with ``watch_trace``), plays a short scenario with the robot's own voice
(its speech service reports the marks), and stops the robot with SIGTERM. Real time,
loopback only, a few seconds. Needs ``pip install 'mentorguide[zenoh]'``.
"""

from __future__ import annotations

import asyncio
import select
import socket
import subprocess
import sys

from mentorguide.backends import backend_speech, open_backend, publish_trace
from mentorguide.backends.zenoh import watch_trace
from mentorguide.clock import RealClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.language import parse
from mentorguide.player.player import Player
from mentorguide.profile import load_profile
from mentorguide.trace import Trace

SCENARIO = (
    "<facial:joy> Hello and welcome! <anim:right_arm;wave;1> I am MENTOR-1, "
    "<look:audience> and this is our robotics lab. <pose:both_arms;open_arms> Let us begin."
)


def start_robot(endpoint: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from mentorguide.cli import main; sys.exit(main())",
            "sim-robot",
            "--zenoh",
            endpoint,
            "--speech-speed",
            "2",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    while select.select([proc.stdout], [], [], 20)[0]:
        line = proc.stdout.readline()
        if line.startswith("ready:") or not line:
            print("robot:", line.strip())
            return proc
    raise RuntimeError("the robot did not start")


async def main() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    robot_process = start_robot(endpoint)
    profile = load_profile("mentor1")
    clock = RealClock()
    watched: list[str] = []

    async def watch() -> None:
        async for event in watch_trace(endpoint):
            watched.append(event["event"])
            if event["event"] == "done":
                return

    try:
        async with open_backend("zenoh", profile, endpoint=endpoint) as robot:
            watcher = asyncio.create_task(watch())
            await asyncio.sleep(0.3)
            trace = Trace()
            publish_trace(robot, trace)
            speech = backend_speech(robot, clock)
            assert speech is not None
            dispatcher = Dispatcher(profile, robot, clock=clock, trace=trace, seed=1)
            player = Player(dispatcher, speech, clock=clock, trace=trace, settle_timeout=20)
            result = await player.play(parse(SCENARIO, profile))
            await asyncio.wait_for(watcher, 5)
    finally:
        robot_process.terminate()
        robot_process.wait(10)
    print(f"played in {result.duration:.1f} s; {len(result.events)} trace events")
    print(f"the watcher saw {len(watched)} of them live, the last one: {watched[-1]!r}")
    print("SPEC invariants:", check_trace(result.events, profile) or "all hold")


if __name__ == "__main__":
    asyncio.run(main())
