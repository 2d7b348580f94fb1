"""One contract, every available backend: the same Actuator behaviour in process, over
Zenoh and over ROS 1 (the latter two against a real ``sim-robot`` process).

A backend that is not available here is skipped with its reason.
"""

from __future__ import annotations

import asyncio
import uuid
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import AsyncExitStack

import pytest

from _support import ROS_ENV, free_port, ros_unavailable
from mentorguide.backends import open_backend
from mentorguide.errors import ActuatorFailed
from mentorguide.profile import Profile
from mentorguide.protocols import Actuator

from .conftest import RobotProcess, command, start_sim_robot

StartRobot = Callable[..., RobotProcess]


def _zenoh_reason() -> str | None:
    try:
        import zenoh  # noqa: F401
    except ImportError:
        return "eclipse-zenoh is not installed"
    return None


@pytest.fixture(scope="module")
def ros_robot() -> Iterator[str]:
    """One ``sim-robot --ros`` for this module's ROS cases (each starts a ROS node: ~2 s);
    the namespace it serves. Each case opens and closes its own controller on it, as the
    same ROS node, so it is the owner every time; their action ids differ."""
    ns = f"c{uuid.uuid4().hex[:8]}"
    robot = start_sim_robot("--ros", "--robot", ns, env=ROS_ENV)
    try:
        yield ns
    finally:
        robot.proc.kill()
        robot.proc.communicate()


@pytest.fixture(
    params=[
        "sim",
        pytest.param("zenoh", marks=pytest.mark.zenoh),
        pytest.param(
            "ros", marks=[pytest.mark.ros, pytest.mark.filterwarnings("ignore::DeprecationWarning")]
        ),
    ]
)
async def actuator(
    request: pytest.FixtureRequest, profile: Profile, sim_robot_process: StartRobot
) -> AsyncIterator[Actuator]:
    name: str = request.param
    options: dict[str, object] = {}
    if name == "zenoh":
        if (why := _zenoh_reason()) is not None:
            pytest.skip(why)
        ep = f"tcp/127.0.0.1:{free_port()}"
        sim_robot_process("--zenoh", ep)
        options = {"endpoint": ep}
    elif name == "ros":
        if (why := ros_unavailable()) is not None:
            pytest.skip(f"ROS: {why}")
        options = {"namespace": request.getfixturevalue("ros_robot")}
    else:
        options = {"progress_interval": 0.1}
    async with AsyncExitStack() as stack:
        yield await stack.enter_async_context(open_backend(name, profile, **options))


async def test_completes_with_rising_progress(actuator: Actuator) -> None:
    seen: list[float] = []
    async with asyncio.timeout(10):
        await actuator.perform(
            command("a", kind="look", target=(2.0, 0.5, 1.6), duration=0.5), seen.append
        )
    assert seen and seen == sorted(seen) and seen[-1] == pytest.approx(1.0)


async def test_cancel_stops_promptly_and_the_agent_is_free_again(actuator: Actuator) -> None:
    loop = asyncio.get_running_loop()
    async with asyncio.timeout(10):
        task = asyncio.create_task(
            actuator.perform(command("b", name="look_around", duration=2.4), lambda f: None)
        )
        await asyncio.sleep(0.4)
        t0 = loop.time()
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        assert loop.time() - t0 < 1.0
        await actuator.perform(command("c", duration=0.3), lambda f: None)


async def test_an_impossible_command_fails_with_the_reason(actuator: Actuator) -> None:
    async with asyncio.timeout(10):
        with pytest.raises(ActuatorFailed, match="moonwalk"):
            await actuator.perform(
                command(
                    "d", kind="pose", agent="right_arm", name="moonwalk", resources=("right_arm",)
                ),
                lambda f: None,
            )


async def test_independent_agents_run_at_once(actuator: Actuator) -> None:
    loop = asyncio.get_running_loop()
    t0 = loop.time()
    async with asyncio.timeout(10):
        await asyncio.gather(
            actuator.perform(
                command(
                    "e",
                    kind="pose",
                    agent="right_arm",
                    name="raised",
                    duration=0.6,
                    resources=("right_arm",),
                ),
                lambda f: None,
            ),
            actuator.perform(
                command(
                    "f",
                    kind="pose",
                    agent="left_arm",
                    name="raised",
                    duration=0.6,
                    resources=("left_arm",),
                ),
                lambda f: None,
            ),
            actuator.perform(
                command(
                    "g",
                    kind="turn",
                    agent="carriage",
                    angle_deg=20.0,
                    duration=0.6,
                    resources=("carriage",),
                ),
                lambda f: None,
            ),
        )
    assert loop.time() - t0 < 1.5
