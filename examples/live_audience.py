"""Live audience and a question: eye contact follows tracked people; a listener asks mid-tour.

A scripted audience (two engaged listeners, one walking across the room, and one who is
not paying attention) replaces the tour's fixed listener positions. Half-way through the
second sentence listener ``anna`` asks how heavy the gripper is: at the end of the
sentence the robot pauses, looks at her, shows it is thinking, answers from the exhibit's
description (offline: the best-matching sentence) and resumes with the next sentence.
Virtual time, a few milliseconds; the trace excerpt is printed.
"""

from __future__ import annotations

import asyncio

from mentorguide.audience import ScriptedPeople, Track
from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.language import parse
from mentorguide.operator import parse_script_entry
from mentorguide.player.player import Player
from mentorguide.player.session import default_tour
from mentorguide.player.speech import open_speech
from mentorguide.profile import load_profile
from mentorguide.questions import AnswerContext
from mentorguide.questions.flow import QuestionFlow, apply_commands
from mentorguide.trace import Trace

SCENARIO = (
    "<facial:joy> Welcome, everybody, to our robotics laboratory. "
    "<exh:soft_gripper> This is our soft gripper, and it is made of silicone rubber. "
    "It can hold an egg <facial:surprise> without breaking it. "
    "<anim:both_arms;open_palms;1> Soft robots are safe around people. "
    "<pose:both_arms;open_arms> Let us move on to the next exhibit."
)
DESCRIPTION = (
    "The soft gripper is made of silicone rubber. It weighs two hundred grams. "
    "Air pressure inflates its fingers, so it can hold an egg without breaking it."
)
AUDIENCE = ScriptedPeople(
    [
        Track("anna", True, ((0.0, 2.0, 1.0, 1.6), (60.0, 2.0, 1.0, 1.6))),
        Track("boris", True, ((0.0, 2.5, -1.5, 1.7), (30.0, 2.5, 1.5, 1.7), (60.0, 2.5, 1.5, 1.7))),
        Track("kid", False, ((0.0, 3.0, 0.0, 1.1), (60.0, 3.0, 0.0, 1.1))),
    ]
)


async def main() -> list[dict[str, object]]:
    profile, tour = load_profile("mentor1"), default_tour()
    clock = LoopClock()
    trace = Trace(clock.now)
    controller = Dispatcher(
        profile, SimRobot(profile), clock=clock, trace=trace, tour=tour, people=AUDIENCE
    )
    player = Player(controller, open_speech("model", clock), clock=clock, trace=trace)

    def context(said: str) -> AnswerContext:
        return AnswerContext(DESCRIPTION, profile, tour, "soft_gripper", narrative=said)

    flow = QuestionFlow(player, context, clock=clock, trace=trace)
    script = [parse_script_entry("8 question #anna How much does it weigh?")]
    driver = asyncio.ensure_future(
        apply_commands(player, script, flow=flow, clock=clock, trace=trace)
    )
    await player.play(parse(SCENARIO, profile, tour))
    await driver
    assert check_trace(trace.events, profile) == [], check_trace(trace.events, profile)
    return trace.events


if __name__ == "__main__":
    events = VirtualClock().run(main())
    shown = ("question", "pause", "answer", "resume")
    for e in events:
        gaze = e["event"] == "start" and e.get("action") == "look:listener"
        if e["event"] in shown or gaze:
            fields = {
                k: e[k]
                for k in ("t", "event", "person", "target", "text", "source", "latency")
                if k in e
            }
            print(fields)
    print("eye contact went to:", sorted({str(e["person"]) for e in events if e.get("person")}))
