"""The console's API: play in scaled time, watch it and pause it over HTTP, as a page would.

Plays a short scenario on the simulated robot at 8× (``ScaledClock``) with the web
console attached in this process, then, from another thread as a browser would, reads
``GET /api/state`` with the token, asks for ``pause`` (the speech stops at its sentence
end) and ``resume``, and prints what it saw. The run's trace records both commands as
``operator`` events with ``"source": "console"``. Loopback only, a few seconds. Needs
``pip install 'mentorguide[console]'``; ``mentorguide play FILE --console 8765`` is the
same from the command line.
"""

from __future__ import annotations

import asyncio
import threading
import time

import httpx

from mentorguide.backends import open_backend
from mentorguide.clock import LoopClock, ScaledClock
from mentorguide.console import Console, RobotFeed, Room
from mentorguide.console.live import PlayOperator
from mentorguide.language import parse
from mentorguide.player.session import default_tour, play_on
from mentorguide.profile import load_profile
from mentorguide.trace import Trace

SCENARIO = (
    "<facial:joy> Good afternoon, and welcome to the laboratory. "
    "<anim:right_arm;wave;1> I am the robot guide of this room. "
    "<look:mentor1_robot> Beside me you can see my spare head and a spare arm. "
    "<pose:left_arm;raised> They are here in case something breaks. Let us go on."
)


def operate(console: Console, seen: list[str]) -> None:
    """What a page does: read the state, send commands with the token."""
    auth = {"Authorization": f"Bearer {console.token}"}

    def state() -> dict[str, object]:
        robots = httpx.get(console.url + "api/state", headers=auth).json()["robots"]
        return dict(robots["mentor_1"])

    while not state()["speaking"]:
        time.sleep(0.05)
    time.sleep(0.4)
    s = state()
    seen.append(f"t={s['t']:.1f} s, saying {s['sentence']['word']!r}: {sorted(s['agents'])}")
    answer = httpx.post(console.url + "api/command", json={"command": "pause"}, headers=auth)
    seen.append(f"pause → {answer.status_code} {answer.json().get('ok')}")
    while not (state()["paused"] and not state()["speaking"]):
        time.sleep(0.05)
    seen.append(f"paused after the sentence: {state()['sentence']['text']!r}")
    again = httpx.post(console.url + "api/command", json={"command": "pause"}, headers=auth)
    seen.append(f"pause again → {again.status_code} {again.json().get('error')}")
    answer = httpx.post(console.url + "api/command", json={"command": "resume"}, headers=auth)
    seen.append(f"resume → {answer.status_code}")


async def main(console: Console, seen: list[str]) -> Trace:
    profile, tour = load_profile("mentor1"), default_tour()
    clock = LoopClock()
    operator = PlayOperator()
    trace = Trace(clock.now)
    feed = console.add_feed(
        RobotFeed(
            "mentor_1",
            Room.from_tour(tour),
            clock.peek,
            operator.handle,
            asyncio.get_running_loop(),
        )
    )
    feed.begin({"event": "header", "schema": 2, "profile": profile.name})
    trace.add_sink(feed.publish)
    console.start("127.0.0.1", 0)
    page = threading.Thread(target=operate, args=(console, seen))
    page.start()
    async with open_backend("sim", profile) as robot:
        await play_on(
            robot,
            parse(SCENARIO, profile, tour),
            profile=profile,
            tour=tour,
            trace=trace,
            clock=clock,
            player_ready=lambda player: operator.attach(player, trace),
        )
    await asyncio.to_thread(page.join)
    await asyncio.to_thread(console.stop)
    return trace


if __name__ == "__main__":
    seen: list[str] = []
    console = Console(token="example-token")
    trace = ScaledClock(8.0).run(main(console, seen))
    print("\n".join(seen))
    for e in trace.of("operator"):
        print(f"trace: {e['t']:.2f} s operator {e['command']} from {e['source']} → {e['result']}")
