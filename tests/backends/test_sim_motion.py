"""The simulated robot's callback motion (``start_motion``, the forest's fast path) does
what ``perform`` in a task does: the same progress at the same loop times, the same body
state and log, the same faults, cancel and loss handling."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest

from mentorguide.backends.sim import Fault, SimRobot
from mentorguide.clock import VirtualClock
from mentorguide.profile import Profile
from mentorguide.protocols import Command

COMMANDS = [
    Command("a1", "right_arm", "pose", "raised", duration=1.0, resources=("right_arm",)),
    Command("a2", "right_arm", "anim", "wave", duration=1.3, resources=("right_arm",)),
    Command("a3", "eyes", "look", target=(1.0, 2.0, 1.5), duration=0.7, resources=("eyes",)),
    Command("a4", "torso", "turn", angle_deg=40.0, duration=2.1, resources=("torso",)),
    Command("a5", "face", "facial", "joy", duration=0.0, resources=("face",)),
]

CASES: dict[str, dict[str, Any]] = {
    "plain": {},
    "interval": {"interval": 0.1},
    "fail at half": {"faults": [Fault("fail", at=0.5)]},
    "fail at once": {"faults": [Fault("fail", at=0.0)]},
    "slow": {"faults": [Fault("slow", factor=2.5)]},
    "hang, cancelled": {"faults": [Fault("hang")], "cancel": 0.9},
    "cancelled mid-motion": {"cancel": 0.61},
    "cancelled before its first step": {"cancel": 0.0},
    "loss scheduled": {"lose": (0.6, 1.0)},
    "lose() called mid-motion": {"lose_later": (0.3, 0.25, 2.0)},
}


def _play(profile: Profile, command: Command, case: dict[str, Any], callback: bool) -> Any:
    robot = SimRobot(
        profile, faults=case.get("faults", ()), progress_interval=case.get("interval", 0.25)
    )
    seen: list[tuple[float, float]] = []

    async def main() -> str:
        loop = asyncio.get_running_loop()
        t0 = loop.time()

        def progress(f: float) -> None:
            seen.append((loop.time() - t0, f))

        if "lose" in case:
            at, secs = case["lose"]
            robot.lose(t0 + at, secs)
        if "lose_later" in case:
            when, ahead, secs = case["lose_later"]
            loop.call_at(t0 + when, lambda: robot.lose(loop.time() + ahead, secs))
        ended: list[BaseException | None] = []
        if callback:
            motion = robot.start_motion(command, progress, ended.append)
            cancel = motion.cancel
        else:
            task = loop.create_task(robot.perform(command, progress))
            cancel = task.cancel  # type: ignore[assignment]
        if "cancel" in case:
            if case["cancel"] == 0.0:
                cancel()
            else:
                loop.call_at(t0 + case["cancel"], cancel)
        if callback:
            await motion.waiter()
            # cancelled before its first step: perform never ran, its task was cancelled
            error = ended[0] if ended else asyncio.CancelledError()
        else:
            try:
                await task
                error = None
            except BaseException as exc:  # what perform raised is compared
                error = exc
        return repr(error)

    outcome = VirtualClock().run(main)
    log = [(e.outcome, e.started, e.ended, e.fraction, e.fault, e.error) for e in robot.log]
    return outcome, seen, log, robot.state.to_dict(), robot.overlaps


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("command", COMMANDS, ids=[c.action_id for c in COMMANDS])
def test_callback_motion_does_what_perform_does(
    profile: Profile, command: Command, name: str
) -> None:
    case = CASES[name]
    by_task = _play(profile, command, case, callback=False)
    by_callbacks = _play(profile, command, case, callback=True)
    assert by_callbacks == by_task


def test_callback_motion_reports_every_tick_and_its_end(profile: Profile) -> None:
    outcome, seen, log, state, _ = _play(profile, COMMANDS[1], {}, callback=True)
    assert outcome == "None"
    assert [f for _, f in seen] == pytest.approx([k * 0.25 / 1.3 for k in range(1, 6)] + [1.0])
    assert seen[-1][0] == pytest.approx(1.3)
    assert log[0][0] == "complete"
    assert state["animating"] == {}


def test_a_loss_mid_motion_is_noticed_when_it_begins(profile: Profile) -> None:
    outcome, seen, log, _, _ = _play(
        profile, COMMANDS[0], {"lose_later": (0.3, 0.25, 2.0)}, callback=True
    )
    assert "RobotLost" in outcome
    assert log[0][0] == "failed" and log[0][2] == pytest.approx(0.55)
    assert [t for t, _ in seen] == pytest.approx([0.25, 0.5])  # then the tick at the loss


def test_a_subclass_that_overrides_perform_is_not_driven_by_callbacks(profile: Profile) -> None:
    class Wrapped(SimRobot):
        async def perform(self, command: Command, on_progress: Any) -> None:
            await super().perform(command, on_progress)

    assert SimRobot(profile).callback_motion is not None
    assert Wrapped(profile).callback_motion is None


def test_a_deadline_is_armed_only_where_the_motion_could_outlast_it(profile: Profile) -> None:
    """On a virtual loop a motion of a robot without faults ends on schedule: a later
    deadline needs no timer. A deadline at its end, any fault, or real time: a timer."""
    command = COMMANDS[0]  # 1.0 s
    fired: list[str] = []

    async def main() -> list[bool]:
        loop = asyncio.get_running_loop()
        now = loop.time()
        plain = SimRobot(profile).start_motion(command, lambda f: None, lambda e: None)
        slow = SimRobot(profile, faults=[Fault("slow", factor=5.0)]).start_motion(
            command, lambda f: None, lambda e: None
        )
        armed = [
            plain.watch(now + 3.0, fired.append, "after the end") is not None,
            plain.watch(now + 1.0, fired.append, "at the end") is not None,
            slow.watch(now + 3.0, fired.append, "slow") is not None,
        ]
        await plain.waiter()
        await slow.waiter()
        await asyncio.sleep(5.0)
        return armed

    assert VirtualClock().run(main) == [False, True, True]
    assert fired == ["at the end", "slow"]  # (nothing cancels them here)

    async def real_time() -> bool:
        loop = asyncio.get_running_loop()
        motion = SimRobot(profile).start_motion(COMMANDS[4], lambda f: None, lambda e: None)
        timer = motion.watch(loop.time() + 60.0, fired.append, "real time")
        await motion.waiter()
        assert timer is not None
        timer.cancel()
        return True

    assert asyncio.run(real_time())
