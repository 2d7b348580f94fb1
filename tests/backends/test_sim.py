"""The simulated robot: timing, progress, cancellation, state and injected faults."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import TypeVar

import pytest

from mentorguide.backends.sim import Fault, SimRobot
from mentorguide.clock import VirtualClock
from mentorguide.errors import ActuatorFailed, BackendUnavailable
from mentorguide.profile import Profile
from mentorguide.protocols import Command

T = TypeVar("T")


def run(main: Callable[[], Awaitable[T]]) -> T:
    return VirtualClock().run(main)


def cmd(action_id: str = "a1", **kw: object) -> Command:
    base: dict[str, object] = {
        "agent": "right_arm",
        "kind": "pose",
        "name": "raised",
        "duration": 1.0,
        "resources": ("right_arm",),
    }
    base.update(kw)
    return Command(action_id=action_id, **base)  # type: ignore[arg-type]


def test_pose_takes_its_duration_with_progress(profile: Profile) -> None:
    robot = SimRobot(profile, progress_interval=0.25)
    seen: list[float] = []

    async def main() -> float:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        await robot.perform(cmd(duration=1.0), seen.append)
        return loop.time() - t0

    elapsed = run(main)
    assert elapsed == pytest.approx(1.0)
    assert seen == pytest.approx([0.25, 0.5, 0.75, 1.0])
    assert robot.state.poses["right_arm"] == "raised"
    assert robot.state.poses["left_arm"] == "neutral"
    assert robot.outcome("a1") == "complete"


def test_pose_on_parent_sets_all_limb_leaves(profile: Profile) -> None:
    robot = SimRobot(profile)

    async def main() -> None:
        await robot.perform(
            cmd(agent="head_and_arms", name="proud", resources=("head", "left_arm", "right_arm")),
            lambda f: None,
        )

    run(main)
    assert {robot.state.poses[k] for k in ("head", "left_arm", "right_arm")} == {"proud"}


def test_cancel_stops_at_once_and_leaves_partial_state(profile: Profile) -> None:
    robot = SimRobot(profile, progress_interval=0.1)

    async def main() -> float:
        loop = asyncio.get_running_loop()
        task = asyncio.create_task(
            robot.perform(
                cmd(
                    kind="turn",
                    agent="carriage",
                    angle_deg=90.0,
                    duration=1.5,
                    resources=("carriage",),
                ),
                lambda f: None,
            )
        )
        await asyncio.sleep(0.5)
        t_cancel = loop.time()
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        return loop.time() - t_cancel

    assert run(main) == pytest.approx(0.0)
    assert robot.outcome("a1") == "cancelled"
    # a third of the way from 0° to 90°: the torso stays where it was cut
    assert robot.state.torso_deg == pytest.approx(30.0, abs=1e-6)


def test_cut_pose_keeps_last_pose_and_records_partial(profile: Profile) -> None:
    robot = SimRobot(profile, progress_interval=0.1)

    async def main() -> None:
        task = asyncio.create_task(robot.perform(cmd(duration=1.0), lambda f: None))
        await asyncio.sleep(0.45)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    run(main)
    assert robot.state.poses["right_arm"] == "neutral"
    what, frac = robot.state.partial["right_arm"]
    assert what == "pose:raised" and 0.3 < frac < 0.5


def test_anim_look_facial_state(profile: Profile) -> None:
    robot = SimRobot(profile)
    during: list[str | None] = []

    async def main() -> None:
        await robot.perform(
            cmd(kind="anim", name="wave", times=2, duration=4.0),
            lambda f: during.append(robot.state.animating.get("right_arm")),
        )
        await robot.perform(
            cmd(
                "a2",
                kind="look",
                agent="head",
                target=(2.0, 1.0, 1.6),
                duration=0.6,
                resources=("head",),
            ),
            lambda f: None,
        )
        await robot.perform(
            cmd(
                "a3",
                kind="facial",
                agent="emotion",
                name="joy",
                duration=0.4,
                resources=("brows", "eyes"),
            ),
            lambda f: None,
        )

    run(main)
    assert during[0] == "wave" and "right_arm" not in robot.state.animating
    assert robot.state.gaze == (2.0, 1.0, 1.6)
    assert robot.state.expression == "joy"
    assert [e.outcome for e in robot.log] == ["complete"] * 3


def test_unknown_pose_fails_with_a_clear_message(profile: Profile) -> None:
    robot = SimRobot(profile)

    async def main() -> None:
        await robot.perform(cmd(name="moonwalk"), lambda f: None)

    with pytest.raises(ActuatorFailed, match=r"right_arm.*moonwalk.*poses: neutral"):
        run(main)
    assert robot.outcome("a1") == "failed"


def test_fault_fail_mid_motion(profile: Profile) -> None:
    robot = SimRobot(
        profile, faults=[Fault("fail", match="right_arm", at=0.5)], progress_interval=0.1
    )
    seen: list[float] = []

    async def main() -> None:
        await robot.perform(cmd(duration=1.0), seen.append)

    with pytest.raises(ActuatorFailed, match="failed at 50%"):
        run(main)
    assert max(seen) < 0.5
    assert robot.log[0].fault == "fail"
    assert robot.state.poses["right_arm"] == "neutral"


def test_fault_hang_never_answers_until_cancelled(profile: Profile) -> None:
    robot = SimRobot(profile, faults=[Fault("hang", match=lambda c: c.kind == "pose")])

    async def main() -> None:
        async with asyncio.timeout(30.0):
            await robot.perform(cmd(duration=0.5), lambda f: None)

    with pytest.raises(TimeoutError):
        run(main)
    assert robot.outcome("a1") == "cancelled"


def test_fault_slow_and_times(profile: Profile) -> None:
    robot = SimRobot(profile, faults=[Fault("slow", factor=3.0, times=1)])

    async def main() -> list[float]:
        loop = asyncio.get_running_loop()
        out = []
        for i in range(2):
            t0 = loop.time()
            await robot.perform(cmd(f"a{i}", duration=1.0), lambda f: None)
            out.append(loop.time() - t0)
        return out

    assert run(main) == pytest.approx([3.0, 1.0])


def test_fault_match_other_agent_is_not_hit(profile: Profile) -> None:
    robot = SimRobot(profile, faults=[Fault("fail", match="left_arm")])

    async def main() -> None:
        await robot.perform(cmd(), lambda f: None)

    run(main)
    assert robot.outcome("a1") == "complete"


def test_overlapping_resources_are_recorded(profile: Profile) -> None:
    robot = SimRobot(profile)

    async def main() -> None:
        await asyncio.gather(
            robot.perform(cmd("a"), lambda f: None),
            robot.perform(cmd("b", kind="anim", name="wave"), lambda f: None),
            robot.perform(cmd("c", agent="left_arm", resources=("left_arm",)), lambda f: None),
        )

    run(main)
    assert robot.overlaps == [("right_arm", "a", "b")]


def test_zero_duration_completes_with_final_progress(profile: Profile) -> None:
    robot = SimRobot(profile)
    seen: list[float] = []

    async def main() -> None:
        await robot.perform(
            cmd(kind="eyes", agent="eyes", name="warm", duration=0.0, resources=("eyes",)),
            seen.append,
        )

    run(main)
    assert seen == [1.0] and robot.state.eyes == "warm"


def test_perform_after_close(profile: Profile) -> None:
    robot = SimRobot(profile)

    async def main() -> None:
        await robot.aclose()
        await robot.perform(cmd(), lambda f: None)

    with pytest.raises(BackendUnavailable, match="after aclose"):
        run(main)


def test_real_time_loop_too(profile: Profile) -> None:
    robot = SimRobot(profile, progress_interval=0.02)
    seen: list[float] = []

    async def main() -> None:
        await robot.perform(cmd(duration=0.1), seen.append)

    asyncio.run(main())
    assert seen[-1] == 1.0 and len(seen) >= 3
