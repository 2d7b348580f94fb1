"""The paper's conflicts, resolved by the multi-agent forest and printed as decisions.

Three situations from the paper, on the simulated MENTOR-1 robot in virtual time:

1. two gestures on the same arm: the second one is ignored while the first is young,
   and delayed (then played) when the first is nearly done;
2. an animation using the head during eye contact: the default gaze shift is pre-empted
   at once by the scenario's nod;
3. pointing at an exhibit on the right while the right arm is busy with another
   animation: the android delegates the pointing gesture to the free mirror arm.

Each line is one trace event (SPEC §7): time, event, action id, action and why.
"""

from __future__ import annotations

from typing import Any

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.language import parse_action
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_tour
from mentorguide.trace import Trace


def _show(event: dict[str, Any]) -> None:
    if event["event"] == "progress":
        return
    why = event.get("reason") or event.get("by") or event.get("waits_for") or ""
    if event["event"] == "delegate":
        why = f"→ {event['delegate']} ({why})"
    elif event["event"] == "cancel":
        why = f"by {why}"
    elif event["event"] == "delay":
        why = f"waits for {why}"
    part = f" (part of {event['parent']})" if "parent" in event else ""
    print(
        f"  t={event['t']:6.2f}  {event['event']:<9}{event['action_id']:<5}"
        f"{event['source']:<11}{event['action']:<34}{why}{part}"
    )


async def main() -> None:
    profile = load_profile("mentor1")
    tour = load_tour(bundled_corpus_path() / "tour.toml")
    clock = LoopClock()
    clock.start()
    trace = Trace()
    trace.add_sink(_show)
    robot = SimRobot(profile)
    dispatcher = Dispatcher(profile, robot, clock=clock, trace=trace, tour=tour, seed=7)
    dispatcher.activate()

    def say(tag: str) -> str:
        return dispatcher.request(parse_action(tag, profile))

    print("1. Two gestures on the same arm")
    say("anim:right_arm;wave;1")  # 2.0 s
    await clock.sleep(0.5)
    say("anim:right_arm;show_space;1")  # 25 % done: equal priority → ignored
    await clock.sleep(1.2)
    say("anim:right_arm;beckon;1")  # 85 % done → delayed, starts when the wave ends
    await clock.sleep(2.5)

    print("\n2. An animation using the head during eye contact")

    def eye_contact() -> bool:
        alive = dispatcher.forest.alive.values()
        return any(r.agent == "head" and r.source == "default" for r in alive)

    while not eye_contact():  # the head's default comes after 3 s of quiet
        await clock.sleep(0.05)
    say("anim:head;nodding;2")
    await clock.sleep(2.0)

    print("\n3. Pointing during another animation: the mirror arm")
    say("anim:right_arm;count_on_fingers;1")
    await clock.sleep(0.5)
    say("exh:soft_gripper")  # on the robot's right
    await dispatcher.settle()

    print("\nStop: every limb to its safe pose")
    await dispatcher.stop()
    problems = check_trace(trace.events, profile)
    print(f"\ninvariants I1–I7: {problems if problems else 'all hold'}")


if __name__ == "__main__":
    VirtualClock().run(main)
