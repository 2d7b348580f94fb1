"""Preempt a scenario mid-sentence: speech stops, every action is cut, limbs go safe.

A visitor asks a question, so the guide must stop at once. ``Player.preempt()`` cancels
the scenario's task group (speech, pending cues) and the dispatcher's actions in the
same clock tick; the move to the safe neutral pose runs in ``finally`` under its own
deadline. Runs in virtual time on the simulated robot.
"""

from __future__ import annotations

import asyncio

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher
from mentorguide.language import parse
from mentorguide.player import Player, TimingModel, default_tour
from mentorguide.profile import load_profile
from mentorguide.trace import Trace

SCENARIO = (
    "<anim:both_arms;stretch_both_ways;2> Robots have been built for centuries, "
    "<anim:head;look_around;1> from clockwork ducks to the machines in this room, "
    "<facial:joy> and each one taught us something new about ourselves."
)


async def main() -> None:
    profile, tour = load_profile("mentor1"), default_tour()
    clock = LoopClock()
    trace = Trace(clock.now)
    robot = SimRobot(profile)
    dispatcher = Dispatcher(profile, robot, clock=clock, trace=trace, tour=tour)
    player = Player(dispatcher, TimingModel(clock), clock=clock, trace=trace)

    task = asyncio.create_task(player.play(parse(SCENARIO, profile, tour)))
    await asyncio.sleep(2.0)  # two seconds into the sentence...
    print(f"preempting at t = {clock.now():.2f} s")
    await player.preempt()
    result = await task

    for e in trace.events:
        if e["event"] in ("cancel", "done") or (
            e["event"] == "start" and e.get("source") == "stop"
        ):
            extra = f"by {e['by']}" if "by" in e else e.get("reason", "")
            print(f"  {e['t']:5.2f}  {e['event']:<6} {e.get('action', ''):<34} {extra}")
    print(f"preempted: {result.preempted}; limbs now: {robot.state.poses}")
    ended = any(e["event"] == "speech_end" for e in trace.events)
    print(f"speech reached its end: {ended} (it was cut at the preemption)")


if __name__ == "__main__":
    VirtualClock().run(main())
