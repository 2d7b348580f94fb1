"""The ROS 1 backend for real: a ``sim-robot --ros`` process and this test as controller.

Needs rospy/actionlib (Debian) and a running master at ``ROS_MASTER_URI`` (CI starts
roscore); skipped with the reason otherwise. Each test uses its own namespace.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import subprocess
import sys
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import pytest

from _support import ROS_ENV, jsonl, ros_marks, spawn
from mentorguide.errors import ActuatorFailed, BackendUnavailable
from mentorguide.profile import Profile
from mentorguide.protocols import SpeechEvent, SpeechMark, Utterance
from mentorguide.tour import Corpus

from .conftest import RobotProcess, command, kill_robot_mid_play

pytestmark = ros_marks()
StartRobot = Callable[..., RobotProcess]
_ENV = ROS_ENV


def _ns() -> str:
    return f"t{uuid.uuid4().hex[:8]}"


async def test_goals_complete_cancel_and_speak(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    from mentorguide.backends import backend_speech, open_backend
    from mentorguide.backends.ros import RosRobot
    from mentorguide.clock import RealClock

    ns = _ns()
    sim_robot_process("--ros", "--robot", ns, env=_ENV)
    async with asyncio.timeout(30), open_backend("ros", profile, namespace=ns) as robot:
        assert isinstance(robot, RosRobot)
        seen: list[float] = []
        await robot.perform(
            command("a", kind="pose", agent="right_arm", name="raised", duration=0.5), seen.append
        )
        assert seen and seen[-1] == 1.0
        await robot.perform(
            command("b", kind="turn", agent="carriage", angle_deg=30.0, duration=0.3),
            lambda f: None,
        )
        task = asyncio.create_task(
            robot.perform(command("c", name="look_around", duration=2.4), lambda f: None)
        )
        await asyncio.sleep(0.6)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        with pytest.raises(ActuatorFailed, match=r"aborted.*no pose 'moonwalk'"):
            await robot.perform(command("d", kind="pose", name="moonwalk"), lambda f: None)
        speech = backend_speech(robot, RealClock())
        assert speech is not None
        events: list[SpeechEvent] = []
        await speech.speak(
            Utterance("Hello, this is the lab.", marks=(SpeechMark("t0", 7),)), events.append
        )
        await asyncio.sleep(0.3)
        state = await robot.state()
    by_name = {e["name"]: e for e in state["log"]}
    assert by_name["raised"]["outcome"] == "complete"
    assert by_name["look_around"]["outcome"] == "cancelled"
    assert state["state"]["poses"]["right_arm"] == "raised"
    assert state["state"]["torso_deg"] == pytest.approx(30.0)
    assert [e.name for e in events if e.kind == "mark"] == ["t0"]
    assert events[0].kind == "start" and events[-1].kind == "end"


async def test_absent_robot_is_reported(profile: Profile) -> None:
    from mentorguide.backends import open_backend

    with pytest.raises(BackendUnavailable, match=r"no robot serves.*sim-robot --ros"):
        async with open_backend("ros", profile, namespace=_ns(), timeout=0.5):
            pass


async def test_killed_robot_fails_pending_goal_quickly(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    from mentorguide.backends import open_backend

    ns = _ns()
    rp = sim_robot_process("--ros", "--robot", ns, env=_ENV)
    async with asyncio.timeout(30), open_backend("ros", profile, namespace=ns) as robot:
        task = asyncio.create_task(
            robot.perform(command("k", name="look_around", duration=10.0), lambda f: None)
        )
        await asyncio.sleep(0.6)
        rp.proc.kill()
        t0 = time.perf_counter()
        with pytest.raises(ActuatorFailed, match="went away"):
            await task
        assert time.perf_counter() - t0 < 5.0


async def test_corpus_scenario_over_ros_to_done(
    profile: Profile, corpus: Corpus, sim_robot_process: StartRobot
) -> None:
    from mentorguide.backends import backend_speech, open_backend
    from mentorguide.clock import RealClock
    from mentorguide.control import check_trace

    from .e2e import play_scenario

    ns = _ns()
    sim_robot_process("--ros", "--robot", ns, "--speech-speed", "12", env=_ENV)
    clock = RealClock()
    async with asyncio.timeout(60), open_backend("ros", profile, namespace=ns) as robot:
        speech = backend_speech(robot, clock)
        assert speech is not None
        result = await play_scenario(robot, speech, profile, corpus, clock)
    events = result.trace.events
    assert events[-1]["event"] == "done" and not result.preempted
    assert check_trace(events, profile) == []
    assert sum(e["event"] == "complete" for e in events) >= 5
    assert [e for e in events if e["event"] == "fail"] == []


async def test_cancel_right_after_sending_is_always_confirmed(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    from mentorguide.backends import open_backend

    ns = _ns()
    sim_robot_process("--ros", "--robot", ns, env=_ENV)
    async with (
        asyncio.timeout(40),
        open_backend("ros", profile, namespace=ns, cancel_timeout=5.0) as robot,
    ):
        slowest = 0.0
        for i in range(20):
            task = asyncio.create_task(
                robot.perform(command(f"q{i}", name="look_around", duration=2.4), lambda f: None)
            )
            await asyncio.sleep((i % 5) * 0.002)
            t0 = time.perf_counter()
            task.cancel()
            with pytest.raises(asyncio.CancelledError):
                await task
            slowest = max(slowest, time.perf_counter() - t0)
    assert slowest < 1.0


async def test_a_dead_controllers_goals_are_stopped_on_the_robot(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    """Safety: a controller node killed mid-goal does not leave the robot moving."""

    from mentorguide.backends import open_backend

    ns = _ns()
    sim_robot_process("--ros", "--robot", ns, env=_ENV)
    code = (
        "import asyncio\n"
        "from mentorguide.backends import open_backend\n"
        "from mentorguide.profile import load_profile\n"
        "from mentorguide.protocols import Command\n"
        "async def main():\n"
        f"    async with open_backend('ros', load_profile('mentor1'), namespace={ns!r}) as r:\n"
        "        print('sending', flush=True)\n"
        "        await r.perform(Command('orphan', 'head', 'anim', 'look_around', times=4, duration=9.6), lambda f: None)\n"
        "asyncio.run(main())\n"
    )
    controller = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env={**os.environ, **_ENV}
    )
    try:
        assert controller.stdout is not None
        assert controller.stdout.readline().strip() == "sending"
        # an observer: the dying controller owns the robot
        async with (
            asyncio.timeout(30),
            open_backend("ros", profile, namespace=ns, claim=False) as robot,
        ):
            await asyncio.sleep(0.8)
            controller.kill()
            controller.wait(5)
            t0 = time.perf_counter()
            outcome = None
            while time.perf_counter() - t0 < 6.0:
                state = await robot.state()
                outcome = next(
                    (e["outcome"] for e in state["log"] if e["name"] == "look_around"), None
                )
                if outcome == "cancelled":
                    break
                await asyncio.sleep(0.2)
    finally:
        if controller.poll() is None:
            controller.kill()
            controller.wait()
    assert outcome == "cancelled"


async def test_move_base_navigates_the_base_and_cancels(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    pytest.importorskip("move_base_msgs", reason="needs Debian python3-move-base-msgs")
    from mentorguide.backends import open_backend

    ns = _ns()
    sim_robot_process(
        "--ros", "--robot", ns, "--base-speed", "2.0", "--base-turn-rate", "180", env=_ENV
    )
    async with asyncio.timeout(40), open_backend("ros", profile, namespace=ns) as robot:
        assert robot.can_navigate  # type: ignore[attr-defined]
        seen: list[float] = []
        t0 = time.monotonic()
        pose = await robot.navigate(1.0, 1.0, 90.0, seen.append)  # type: ignore[attr-defined]
        took = time.monotonic() - t0
        # turn 45° (0.25 s), drive 1.41 m (0.71 s), turn 45° (0.25 s)
        assert pose == (1.0, 1.0, 90.0) and 1.0 <= took <= 4.0
        assert seen and seen[-1] == 1.0
        state = await robot.state()  # type: ignore[attr-defined]
        assert state["state"]["base"] == pytest.approx([1.0, 1.0, 90.0])
        task = asyncio.create_task(robot.navigate(1.0, 9.0, 90.0, lambda f: None))  # type: ignore[attr-defined]
        await asyncio.sleep(1.5)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        await asyncio.sleep(0.5)
        base = (await robot.state())["state"]["base"]  # type: ignore[attr-defined]
        assert 1.5 < base[1] < 6.0  # halted on the way
        # read back from the feedback the halting base sent (the tour's next bearings)
        assert robot.base_pose == pytest.approx(base, abs=1e-6)  # type: ignore[attr-defined]


def test_one_controller_node_at_a_time(sim_robot_process: StartRobot, tmp_path: object) -> None:
    """SPEC §12 on ROS: a second controller is refused naming the owner node (at connect,
    and its goals); after the owner exits, a new controller is served."""

    ns = _ns()
    sim_robot_process("--ros", "--robot", ns, env=_ENV)
    owner_code = (
        "import asyncio, sys\n"
        "from mentorguide.backends import open_backend\n"
        "from mentorguide.backends.ros import ensure_node\n"
        "from mentorguide.profile import load_profile\n"
        "from mentorguide.protocols import Command\n"
        "async def main():\n"
        f"    async with open_backend('ros', load_profile('mentor1'), namespace={ns!r}) as r:\n"
        "        await r.perform(Command('a1', 'head', 'anim', 'nodding', duration=0.8,"
        " resources=('head',)), lambda f: None)\n"
        "        print('owner', ensure_node('x'), flush=True)\n"
        "        sys.stdin.readline()\n"
        "asyncio.run(main())\n"
    )
    second_code = (
        "import asyncio, sys\n"
        "from mentorguide.backends import open_backend\n"
        "from mentorguide.errors import RobotBusy\n"
        "from mentorguide.profile import load_profile\n"
        "from mentorguide.protocols import Command\n"
        "async def main():\n"
        "    try:\n"
        f"        async with open_backend('ros', load_profile('mentor1'), namespace={ns!r}) as r:\n"
        "            await r.perform(Command('a1', 'head', 'anim', 'nodding', duration=0.8,"
        " resources=('head',)), lambda f: None)\n"
        "    except RobotBusy as exc:\n"
        "        print('refused:', exc.owner, exc, flush=True)\n"
        "        sys.exit(4)\n"
        "    print('served', flush=True)\n"
        "asyncio.run(main())\n"
    )
    env = {**os.environ, **_ENV}
    owner = subprocess.Popen(
        [sys.executable, "-c", owner_code],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert owner.stdout is not None
        line = owner.stdout.readline().split()
        assert line[:1] == ["owner"], line
        owner_node = line[1]
        second = subprocess.run(
            [sys.executable, "-c", second_code], capture_output=True, text=True, env=env, timeout=60
        )
        assert second.returncode == 4, second.stdout + second.stderr
        assert (
            f"refused: {owner_node}" in second.stdout
            and "one controller at a time" in second.stdout
        )
        assert owner.stdin is not None
        owner.stdin.write("\n")
        owner.stdin.flush()
        owner.wait(20)
    finally:
        if owner.poll() is None:
            owner.kill()
            owner.wait()
    time.sleep(1.5)  # the robot pings the owner every 0.5 s
    again = subprocess.run(
        [sys.executable, "-c", second_code], capture_output=True, text=True, env=env, timeout=60
    )
    assert again.returncode == 0 and "served" in again.stdout, again.stdout + again.stderr


def test_killing_the_robot_mid_play_ends_robot_lost(
    sim_robot_process: StartRobot, tmp_path: Path
) -> None:
    """SPEC §12 on ROS: no action status for dead_after (2 s) → the run ends robot_lost."""
    ns = _ns()
    robot = sim_robot_process("--ros", "--robot", ns, env=_ENV)
    out = tmp_path / "run.jsonl"
    play, err, took = kill_robot_mid_play(
        robot, "--backend", "ros", "--robot", ns, trace=str(out), env=_ENV
    )
    assert play.returncode == 3, err
    assert "robot lost" in err and ns in err
    assert took < 8.0  # dead_after (2 s) + the safe-pose attempt + the interpreter's exit
    events = jsonl(out)
    assert events[-1]["event"] == "done" and events[-1]["reason"] == "robot_lost"


def _listening_addresses(pid: int) -> set[str]:
    """The local addresses of the TCP sockets process ``pid`` listens on (Linux /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        with contextlib.suppress(OSError):
            link = os.readlink(fd)
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
    found: set[str] = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            cols = line.split()
            if cols[3] == "0A" and cols[9] in inodes:  # LISTEN
                found.add(cols[1].rsplit(":", 1)[0])
    return found


def test_the_ros_robot_listens_on_loopback_without_ros_ip() -> None:
    """QA: without ROS_IP/ROS_HOSTNAME rospy bound its XML-RPC and TCPROS servers to
    0.0.0.0, so `sim-robot --ros` took unauthenticated goals from any interface."""
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_IP", "ROS_HOSTNAME")}
    env.update(_ENV)
    proc = spawn("sim-robot", "--ros", "--robot", _ns(), env=env, inherit_env=False)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith("ready:"), line + proc.stderr.read()  # type: ignore[union-attr]
        addresses = _listening_addresses(proc.pid)
        assert addresses, "no listening socket found"
        loopback = {"0100007F", "00000000000000000000000001000000"}  # 127.0.0.1, ::1
        assert addresses <= loopback, addresses
    finally:
        proc.terminate()
        proc.communicate(timeout=10)


def test_a_non_loopback_ros_ip_needs_allow_remote() -> None:
    """ROS_IP set to a non-loopback address is refused with the fix, like Zenoh's."""
    from mentorguide.backends.ros import ros_bind_check

    with pytest.raises(BackendUnavailable, match="--allow-remote"):
        ros_bind_check({"ROS_IP": "192.0.2.7"}, allow_remote=False)
    warning = ros_bind_check({"ROS_IP": "192.0.2.7"}, allow_remote=True)
    assert warning is not None and "not authenticated" in warning
    assert ros_bind_check({"ROS_IP": "127.0.0.1"}, allow_remote=False) is None
    env: dict[str, str] = {}
    assert ros_bind_check(env, allow_remote=False) is None
    assert env["ROS_IP"] == "127.0.0.1"  # the default made explicit for rospy
