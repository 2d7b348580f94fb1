"""Middleware safety over Zenoh, with real processes (SPEC §12): a robot that dies mid-run,
one controller at a time, loopback unless told otherwise, a Zenoh configuration file.

Every test uses its own loopback port and bounds its waits.
"""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

pytest.importorskip(
    "zenoh", reason="eclipse-zenoh is not installed (pip install 'mentorguide[zenoh]')"
)

from _support import MAIN as _MAIN
from _support import free_port
from _support import jsonl as _events
from _support import zenoh_endpoint as _endpoint
from mentorguide.backends import open_backend
from mentorguide.backends.zenoh import ZenohRobot, is_loopback, remote_warning, zenoh_config
from mentorguide.errors import BackendUnavailable, RobotBusy, RobotLost
from mentorguide.profile import Profile
from mentorguide.tour import Corpus

from .conftest import RobotProcess, command, kill_robot_mid_play

pytestmark = pytest.mark.zenoh

StartRobot = Callable[..., RobotProcess]
_SHORT = "Hello <facial:joy> there, <look:listener> and welcome."


# --------------------------------------------------------------------------- robot lost


def test_killing_the_robot_mid_play_ends_robot_lost_at_once(
    tmp_path: Path, sim_robot_process: StartRobot
) -> None:
    """Issue 10: the controller played on for 27 s, 30 actions failed, exit 0."""
    ep = _endpoint()
    robot = sim_robot_process("--zenoh", ep)
    out = tmp_path / "run.jsonl"
    play, err, took = kill_robot_mid_play(
        robot, "--backend", "zenoh", "--zenoh-endpoint", ep, trace=str(out), timeout=20
    )
    assert play.returncode == 3, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "robot lost" in lines[0] and ep in lines[0], err
    assert took < 4.0  # about a second, plus the interpreter's exit
    events = _events(out)
    done = events[-1]
    assert done["event"] == "done" and done["reason"] == "robot_lost"
    assert not [e for e in events if e["event"] == "speech_end"]  # speech was stopped
    fails = [e for e in events if e["event"] == "fail"]
    assert len(fails) < 12  # what was running, and the safe poses: not the whole scenario


async def test_the_backend_says_when_its_robot_is_lost_and_back(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    """The library-level signal the tour builds on: wait_lost, then wait_alive."""
    ep = _endpoint()
    first = sim_robot_process("--zenoh", ep)
    async with asyncio.timeout(60), open_backend("zenoh", profile, endpoint=ep) as robot:
        assert isinstance(robot, ZenohRobot) and robot.alive
        first.proc.kill()
        t0 = time.perf_counter()
        lost = await robot.wait_lost()
        assert time.perf_counter() - t0 < 1.0
        assert isinstance(lost, RobotLost) and "went away" in str(lost)
        with pytest.raises(RobotLost):
            await robot.perform(command("x"), lambda f: None)
        assert not await robot.wait_alive(0.3)
        first.proc.communicate()
        sim_robot_process("--zenoh", ep)  # a new robot process on the same endpoint
        assert await robot.wait_alive(20.0)
        await robot.perform(command("y", duration=0.2), lambda f: None)  # claimed again


# --------------------------------------------------------------------------- ownership


def test_a_second_controller_is_refused_until_the_first_one_exits(
    tmp_path: Path, profile: Profile, sim_robot_process: StartRobot
) -> None:
    """Issue 10: two controllers both drove one robot ("duplicate action id"), both exit 0."""
    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    text = tmp_path / "short.txt"
    text.write_text(_SHORT, encoding="utf-8")
    play = ("play", str(text), "--backend", "zenoh", "--zenoh-endpoint", ep, "--quiet")

    async def first_owner() -> str:
        async with asyncio.timeout(60), open_backend("zenoh", profile, endpoint=ep) as owner:
            assert isinstance(owner, ZenohRobot)
            with pytest.raises(RobotBusy, match=owner.controller_id) as refused:
                async with open_backend("zenoh", profile, endpoint=ep):
                    pass
            assert refused.value.owner == owner.controller_id
            second = await asyncio.to_thread(subprocess.run, [sys.executable, "-c", _MAIN, *play],
                                             capture_output=True, text=True, timeout=60)  # fmt: skip
            assert second.returncode == 4, second.stderr
            assert "refused" in second.stderr and owner.controller_id in second.stderr
            assert "one controller at a time" in second.stderr
            return owner.controller_id

    asyncio.run(first_owner())
    # the first controller has closed its session: its claim ended, a new one is served
    again = subprocess.run(
        [sys.executable, "-c", _MAIN, *play], capture_output=True, text=True, timeout=60
    )
    assert again.returncode == 0, again.stderr
    assert "summary" in again.stdout


async def test_commands_from_a_controller_that_is_not_the_owner_are_refused(
    profile: Profile, sim_robot_process: StartRobot
) -> None:
    """Even without claiming first, another controller's commands are refused by the robot."""
    from mentorguide.errors import ActuatorFailed

    ep = _endpoint()
    sim_robot_process("--zenoh", ep)
    async with (
        asyncio.timeout(30),
        open_backend("zenoh", profile, endpoint=ep) as owner,
        open_backend("zenoh", profile, endpoint=ep, claim=False) as intruder,
    ):
        assert isinstance(owner, ZenohRobot) and isinstance(intruder, ZenohRobot)
        with pytest.raises(ActuatorFailed, match=f"driven by controller {owner.controller_id}"):
            await intruder.perform(command("a1"), lambda f: None)
        await owner.perform(command("a1", duration=0.2), lambda f: None)  # same id, no clash


# --------------------------------------------------------------------------- endpoints


@pytest.mark.parametrize(
    ("endpoint", "local"),
    [
        ("tcp/127.0.0.1:7447", True),
        ("tcp/127.8.9.1:7447", True),
        ("tcp/localhost:7447", True),
        ("tcp/[::1]:7447", True),
        ("udp/127.0.0.1:7447#iface=lo", True),
        ("unixsock-stream//tmp/robot.sock", True),
        ("tcp/0.0.0.0:17448", False),
        ("tcp/[::]:7447", False),
        ("tcp/192.168.1.20:7447", False),
        ("tls/robot.lab.example:7447", False),
    ],
)
def test_loopback_endpoints(endpoint: str, local: bool) -> None:
    assert is_loopback(endpoint) is local
    assert (remote_warning([endpoint]) is None) is local


def test_a_non_loopback_endpoint_needs_allow_remote() -> None:
    """Issue 10: `sim-robot --zenoh tcp/0.0.0.0:17448` listened on every interface."""
    ep = f"tcp/0.0.0.0:{free_port()}"
    proc = subprocess.run(
        [sys.executable, "-c", _MAIN, "sim-robot", "--zenoh", ep],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert proc.returncode == 2 and "ready" not in proc.stdout
    assert "not a loopback address" in proc.stderr and "--allow-remote" in proc.stderr
    with pytest.raises(BackendUnavailable, match="allow_remote=True"):
        zenoh_config(mode="peer", listen=[ep])
    assert zenoh_config(mode="peer", listen=[ep], allow_remote=True) is not None


def test_allow_remote_warns_that_commands_are_unauthenticated(tmp_path: Path) -> None:
    """The controller side: the warning comes before connecting (0.0.0.0 reaches only this
    machine, and nothing listens on that port: no packet leaves loopback)."""
    text = tmp_path / "short.txt"
    text.write_text(_SHORT, encoding="utf-8")
    args = ["play", str(text), "--backend", "zenoh", "--quiet"]
    ep = f"tcp/0.0.0.0:{free_port()}"
    refused = subprocess.run(
        [sys.executable, "-c", _MAIN, *args, "--zenoh-endpoint", ep],
        capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert refused.returncode == 2 and "--allow-remote" in refused.stderr
    allowed = subprocess.run(
        [sys.executable, "-c", _MAIN, *args, "--zenoh-endpoint", ep, "--allow-remote"],
        capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert allowed.returncode == 2  # nothing listens there
    warning = allowed.stderr.splitlines()[0]
    assert "warning" in warning and "not authenticated" in warning and "--zenoh-config" in warning


# --------------------------------------------------------------------------- config file


def test_a_zenoh_config_file_is_used_on_both_sides(
    tmp_path: Path, profile: Profile, corpus: Corpus, sim_robot_process: StartRobot
) -> None:
    cfg = tmp_path / "zenoh.json5"
    cfg.write_text(
        "{\n  // a shorter lease: a dead link is noticed in 2 s\n"
        "  transport: { link: { tx: { lease: 2000, keep_alive: 4 } } },\n}\n",
        encoding="utf-8",
    )
    ep = _endpoint()
    sim_robot_process("--zenoh", ep, "--zenoh-config", str(cfg))
    config = zenoh_config(mode="client", connect=[ep], config_file=cfg)
    assert json.loads(config.get_json("transport/link/tx/lease")) == 2000
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False

    async def drive() -> None:
        async with (
            asyncio.timeout(30),
            open_backend("zenoh", profile, endpoint=ep, config_file=cfg) as robot,
        ):
            await robot.perform(command("c1", duration=0.2), lambda f: None)

    asyncio.run(drive())


@pytest.mark.parametrize("command", [("sim-robot", "--zenoh"), ("router", "--listen")])
def test_a_bad_zenoh_config_is_named_without_quoting_its_lines(
    tmp_path: Path, command: tuple[str, str]
) -> None:
    cfg = tmp_path / "bad.json5"
    cfg.write_text('{ mode: "peer",\n  secret_looking: \n hunter2-private-key }\n', "utf-8")
    proc = subprocess.run(
        [sys.executable, "-c", _MAIN, *command, _endpoint(), "--zenoh-config", str(cfg)],
        capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert proc.returncode == 2
    assert f"--zenoh-config {cfg}: not a valid Zenoh configuration" in proc.stderr
    assert "hunter2" not in proc.stderr


def test_router_allow_remote_is_honoured() -> None:
    """QA: `router --listen tcp/0.0.0.0:P --allow-remote` printed its warning and then
    refused the endpoint (exit 2): the flag never reached the Zenoh configuration."""
    ep = f"tcp/0.0.0.0:{free_port()}"
    proc = subprocess.Popen(
        [sys.executable, "-c", _MAIN, "router", "--listen", ep, "--allow-remote"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # "ready: ..." or EOF when it exits
        assert line.startswith("ready:"), proc.communicate(timeout=10)[1]
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert "warning" in err and "not authenticated" in err


def test_router_takes_a_zenoh_config_file_like_the_other_commands(tmp_path: Path) -> None:
    """Session 3: `router` had no --zenoh-config (play, tour and sim-robot have it)."""
    from _support import finish, spawn, wait_for_line

    cfg = tmp_path / "router.json5"
    cfg.write_text(
        '{\n  metadata: { name: "fleet-router-7" },\n'
        "  adminspace: { enabled: true, permissions: { read: true, write: false } },\n}\n",
        encoding="utf-8",
    )
    ep = _endpoint()
    router = spawn("router", "--listen", ep, "--zenoh-config", str(cfg))
    try:
        wait_for_line(router, "ready:")
        import zenoh

        session = zenoh.open(zenoh_config(mode="client", connect=[ep]))
        try:  # the router's own admin space shows the file's settings
            replies = [r.ok for r in session.get("@/*/router", timeout=5.0) if r.ok is not None]
        finally:
            session.close()
        (info,) = [json.loads(r.payload.to_bytes()) for r in replies]
        assert info["metadata"] == {"name": "fleet-router-7"}
        assert info["locators"] == [ep]  # mentorguide's endpoint over the file's
    finally:
        router.terminate()
        finish(router, 10)
    # the same errors as sim-robot's: a missing file (a bad one: the test above)
    missing = subprocess.run(
        [sys.executable, "-c", _MAIN, "router", "--listen", _endpoint(), "--zenoh-config",
         str(tmp_path / "nope.json5")],
        capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert missing.returncode == 2 and "ready" not in missing.stdout
    assert f"--zenoh-config {tmp_path / 'nope.json5'}: no such file" in missing.stderr
