"""The Zenoh backend for real: a ``sim-robot --zenoh`` process and this test as controller.

Every test uses its own loopback port and bounds its waits.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

import pytest

pytest.importorskip(
    "zenoh", reason="eclipse-zenoh is not installed (pip install 'mentorguide[zenoh]')"
)

from mentorguide.backends import backend_speech, open_backend, publish_trace
from mentorguide.backends.zenoh import ZenohRobot, import_zenoh, watch_trace, zenoh_config
from mentorguide.clock import RealClock
from mentorguide.errors import ActuatorFailed, BackendUnavailable
from mentorguide.profile import Profile
from mentorguide.protocols import SpeechEvent, SpeechMark, Utterance
from mentorguide.tour import Corpus
from mentorguide.trace import Trace

from .conftest import RobotProcess, command, free_port

pytestmark = pytest.mark.zenoh

StartRobot = Callable[..., RobotProcess]


def _endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


async def test_command_completes_with_streamed_progress(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    seen: list[float] = []
    async with asyncio.timeout(15), open_backend("zenoh", profile, endpoint=ep) as robot:
        t0 = time.perf_counter()
        await robot.perform(
            command(
                "a1",
                kind="pose",
                agent="right_arm",
                name="raised",
                duration=0.5,
                resources=("right_arm",),
            ),
            seen.append,
        )
        elapsed = time.perf_counter() - t0
        assert isinstance(robot, ZenohRobot)
        state = await robot.state()
    assert 0.45 < elapsed < 2.0
    assert len(seen) >= 3 and seen == sorted(seen) and seen[-1] == 1.0
    assert state["state"]["poses"]["right_arm"] == "raised"
    assert state["log"][0]["outcome"] == "complete"


async def test_cancel_reaches_the_remote_actuator(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    async with asyncio.timeout(15), open_backend("zenoh", profile, endpoint=ep) as robot:
        assert isinstance(robot, ZenohRobot)
        task = asyncio.create_task(
            robot.perform(command("long", name="look_around", duration=2.4), lambda f: None)
        )
        await asyncio.sleep(0.6)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        state = await robot.state()
        # the robot is free again: a new command on the same agent runs to the end
        await robot.perform(command("next", duration=0.3), lambda f: None)
    entry = next(e for e in state["log"] if e["action_id"] == "long")
    assert entry["outcome"] == "cancelled"
    assert 0.1 < entry["fraction"] < 0.6


async def test_robot_failure_is_reported(profile: Profile, sim_robot_process: StartRobot) -> None:
    ep = _endpoint()
    sim_robot_process("--zenoh", ep, "--fault", "fail:left_arm")
    async with asyncio.timeout(15), open_backend("zenoh", profile, endpoint=ep) as robot:
        with pytest.raises(ActuatorFailed, match=r"left_arm.*injected fault"):
            await robot.perform(
                command("f", agent="left_arm", kind="pose", name="raised", resources=("left_arm",)),
                lambda f: None,
            )
        with pytest.raises(ActuatorFailed, match="no pose 'moonwalk'"):
            await robot.perform(command("g", kind="pose", name="moonwalk"), lambda f: None)


async def test_killing_the_robot_mid_command_fails_quickly(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    ep = _endpoint()
    rp = sim_robot_process("--zenoh", ep)
    async with asyncio.timeout(15), open_backend("zenoh", profile, endpoint=ep) as robot:
        task = asyncio.create_task(
            robot.perform(command("k", name="look_around", duration=5.0), lambda f: None)
        )
        await asyncio.sleep(0.5)
        rp.proc.kill()
        t0 = time.perf_counter()
        with pytest.raises(ActuatorFailed, match="robot"):
            await task
        assert time.perf_counter() - t0 < 3.0
        await asyncio.sleep(0.2)
        with pytest.raises((BackendUnavailable, ActuatorFailed), match=r"gone|went away"):
            await robot.perform(command("after"), lambda f: None)


async def test_nothing_at_the_endpoint_is_reported(profile: Profile) -> None:
    ep = _endpoint()
    t0 = time.perf_counter()
    with pytest.raises(BackendUnavailable, match=rf"{ep}.*sim-robot --zenoh {ep}"):
        async with open_backend("zenoh", profile, endpoint=ep):
            pass
    assert time.perf_counter() - t0 < 5.0


async def test_a_zenoh_node_without_a_robot_is_reported(profile: Profile) -> None:
    zenoh = import_zenoh()
    ep = _endpoint()
    node = zenoh.open(zenoh_config(mode="peer", listen=[ep]))
    try:
        with pytest.raises(BackendUnavailable, match="no robot 'mentor_1' is alive"):
            async with open_backend("zenoh", profile, endpoint=ep, timeout=0.5):
                pass
    finally:
        node.close()


async def test_remote_speech_reports_marks(profile: Profile, sim_robot_process: StartRobot) -> None:
    ep = _endpoint()
    sim_robot_process("--zenoh", ep, "--speech-speed", "4")
    utterance = Utterance(
        "Hello, this is the robot lab.", marks=(SpeechMark("t0", 7), SpeechMark("t1", 20))
    )
    async with asyncio.timeout(15), open_backend("zenoh", profile, endpoint=ep) as robot:
        speech = backend_speech(robot, RealClock())
        assert speech is not None
        plan = await speech.prepare(utterance)  # type: ignore[attr-defined]
        events: list[SpeechEvent] = []
        await speech.speak(utterance, events.append)
    kinds = [e.kind for e in events]
    assert kinds[0] == "start" and kinds[-1] == "end"
    assert [e.name for e in events if e.kind == "mark"] == ["t0", "t1"]
    assert set(plan.mark_times()) == {"t0", "t1"}
    assert [e.t for e in events] == sorted(e.t for e in events)


async def test_trace_is_published_live_for_a_watcher(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    got: list[dict[str, object]] = []

    async def watch() -> None:
        async for event in watch_trace(ep):
            got.append(event)
            if event["event"] == "done":
                return

    async with asyncio.timeout(15), open_backend("zenoh", profile, endpoint=ep) as robot:
        watcher = asyncio.create_task(watch())
        await asyncio.sleep(0.5)  # let the watcher's subscription propagate
        trace = Trace(clock=lambda: 0.0)
        assert publish_trace(robot, trace)
        trace.emit("start", agent="head", action_id="x")
        trace.emit("done")
        await watcher
    assert [e["event"] for e in got] == ["start", "done"]


def test_sigterm_closes_the_robot_cleanly(sim_robot_process: StartRobot) -> None:
    rp = sim_robot_process("--zenoh", _endpoint())
    out = rp.terminate()
    assert rp.proc.returncode == 0
    assert "sessions closed" in out


async def test_corpus_scenario_over_zenoh_to_done(
    profile: Profile, corpus: Corpus, sim_robot_process: StartRobot
) -> None:
    from mentorguide.control import check_trace

    from .e2e import play_scenario

    ep = _endpoint()
    sim_robot_process("--zenoh", ep, "--speech-speed", "12")
    clock = RealClock()
    async with asyncio.timeout(60), open_backend("zenoh", profile, endpoint=ep) as robot:
        speech = backend_speech(robot, clock)
        assert speech is not None and isinstance(robot, ZenohRobot)
        result = await play_scenario(robot, speech, profile, corpus, clock)
        state = await robot.state()
    events = result.trace.events
    assert events[-1]["event"] == "done" and not result.preempted
    assert check_trace(events, profile) == []
    assert sum(e["event"] == "complete" for e in events) >= 5
    assert [e for e in events if e["event"] == "fail"] == []
    assert set(state["state"]["poses"].values()) == {"neutral"}  # stop sent every limb to safe


async def test_killing_the_robot_mid_scenario_ends_without_a_hang(
    profile: Profile, corpus: Corpus, sim_robot_process: StartRobot
) -> None:

    from .e2e import play_scenario

    ep = _endpoint()
    rp = sim_robot_process("--zenoh", ep)
    clock = RealClock()
    async with asyncio.timeout(60), open_backend("zenoh", profile, endpoint=ep) as robot:
        # local voice, remote body: the scenario keeps talking while the body dies
        from mentorguide.player.speech import TimingModel

        async def kill_soon() -> None:
            await asyncio.sleep(1.5)
            rp.proc.kill()

        killer = asyncio.create_task(kill_soon())
        t0 = time.perf_counter()
        result = await play_scenario(robot, TimingModel(clock, speed=12), profile, corpus, clock)
        await killer
    events = result.trace.events
    assert events[-1]["event"] == "done"
    fails = [e for e in events if e["event"] == "fail"]
    assert fails, "actions after the kill must fail"
    assert any("went away" in str(e.get("reason")) or "gone" in str(e.get("reason")) for e in fails)
    assert time.perf_counter() - t0 < 45


async def test_cancel_right_after_sending_is_always_confirmed(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    """A cancel that reaches the robot before (or together with) its command still ends it."""
    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    async with (
        asyncio.timeout(30),
        open_backend("zenoh", profile, endpoint=ep, cancel_timeout=5.0) as robot,
    ):
        assert isinstance(robot, ZenohRobot)
        slowest = 0.0
        for i in range(40):
            task = asyncio.create_task(
                robot.perform(command(f"q{i}", name="look_around", duration=2.4), lambda f: None)
            )
            await asyncio.sleep((i % 5) * 0.002)
            t0 = time.perf_counter()
            task.cancel()
            with pytest.raises(asyncio.CancelledError):
                await task
            slowest = max(slowest, time.perf_counter() - t0)
        state = await robot.state()
    assert slowest < 1.0  # confirmed by the robot, not ended by cancel_timeout
    outcomes = {e["action_id"]: e["outcome"] for e in state["log"]}
    assert all(outcomes.get(f"q{i}", "cancelled") == "cancelled" for i in range(40))


async def test_a_dead_controllers_commands_are_stopped_on_the_robot(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    """Safety: a controller that dies mid-command does not leave the robot moving."""
    import subprocess
    import sys

    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    code = (
        "import asyncio\n"
        "from mentorguide.backends import open_backend\n"
        "from mentorguide.profile import load_profile\n"
        "from mentorguide.protocols import Command\n"
        "async def main():\n"
        f"    async with open_backend('zenoh', load_profile('mentor1'), endpoint={ep!r}) as r:\n"
        "        print('sending', flush=True)\n"
        "        await r.perform(Command('orphan', 'head', 'anim', 'look_around', times=4, duration=9.6), lambda f: None)\n"
        "asyncio.run(main())\n"
    )
    controller = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert controller.stdout is not None
        assert controller.stdout.readline().strip() == "sending"
        # an observer: it reads the robot's state without claiming it (the dying
        # controller owns the robot)
        async with (
            asyncio.timeout(20),
            open_backend("zenoh", profile, endpoint=ep, claim=False) as robot,
        ):
            assert isinstance(robot, ZenohRobot)
            await asyncio.sleep(0.8)
            controller.kill()
            controller.wait(5)
            t0 = time.perf_counter()
            outcome = None
            while time.perf_counter() - t0 < 5.0:
                state = await robot.state()
                outcome = {e["action_id"]: e["outcome"] for e in state["log"]}.get("orphan")
                if outcome == "cancelled":
                    break
                await asyncio.sleep(0.1)
    finally:
        if controller.poll() is None:
            controller.kill()
            controller.wait()
    assert outcome == "cancelled"
    assert time.perf_counter() - t0 < 5.0


async def test_navigation_over_zenoh_moves_the_base_and_cancels(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    async with asyncio.timeout(20), open_backend("zenoh", profile, endpoint=ep) as robot:
        seen: list[float] = []
        t0 = time.monotonic()
        pose = await robot.navigate(1.0, 0.0, 0.0, seen.append, speed=2.0, turn_rate=180.0)  # type: ignore[attr-defined]
        took = time.monotonic() - t0
        assert pose == (1.0, 0.0, 0.0) and 0.4 <= took <= 3.0
        assert seen and seen == sorted(seen)
        state = await robot.state()  # type: ignore[attr-defined]
        assert state["state"]["base"] == pytest.approx([1.0, 0.0, 0.0])
        task = asyncio.create_task(robot.navigate(5.0, 0.0, 0.0, lambda f: None, speed=1.0))  # type: ignore[attr-defined]
        await asyncio.sleep(1.0)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        await asyncio.sleep(0.3)
        base = (await robot.state())["state"]["base"]  # type: ignore[attr-defined]
        assert 1.3 < base[0] < 3.5  # halted on the way
        assert robot.base_pose == pytest.approx(base)  # type: ignore[attr-defined]  # read back
