"""Fixtures for backend tests: free loopback ports and a real ``sim-robot`` subprocess."""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import pytest

from _support import MAIN as _MAIN
from _support import finish, free_port, spawn, wait_for_line
from mentorguide.protocols import Command
from mentorguide.tour import bundled_corpus_path

__all__ = ["_MAIN", "RobotProcess", "command", "free_port", "start_sim_robot"]

LONG_SCENARIO = bundled_corpus_path() / "soft_gripper" / "scenario.txt"
"""A corpus scenario of about a minute: a robot killed 3 s in dies mid-play."""


def command(action_id: str = "a1", **fields: object) -> Command:
    """A backend command for tests: a head nod unless told otherwise; the resources
    default to the agent's own (right for the leaf agents these tests use)."""
    base: dict[str, object] = {"agent": "head", "kind": "anim", "name": "nodding", "duration": 0.8}
    base.update(fields)
    base.setdefault("resources", (base["agent"],))
    return Command(action_id=action_id, **base)  # type: ignore[arg-type]


@dataclass
class RobotProcess:
    """A ``mentorguide sim-robot`` child process and the first line it printed."""

    proc: subprocess.Popen[str]
    ready_line: str

    def terminate(self, timeout: float = 10.0) -> str:
        """SIGTERM, wait, and return what it printed afterwards (kill on timeout)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            out, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
            raise AssertionError("sim-robot did not exit within 10 s of SIGTERM") from None
        return out


def start_sim_robot(
    *args: str, timeout: float = 40.0, env: dict[str, str] | None = None
) -> RobotProcess:
    """Start ``mentorguide sim-robot ARGS`` and wait for its ``ready:`` line."""
    proc = spawn("sim-robot", *args, env=env)
    return RobotProcess(proc, wait_for_line(proc, "ready:", timeout))


def kill_robot_mid_play(
    robot: RobotProcess,
    *backend: str,
    trace: str,
    timeout: float = 30.0,
    env: dict[str, str] | None = None,
) -> tuple[subprocess.Popen[str], str, float]:
    """``play`` :data:`LONG_SCENARIO` on ``robot`` (``backend`` arguments), kill the robot 3 s
    after play starts; the finished play process, its stderr, and how long it took to exit
    after the kill."""
    play = spawn("play", str(LONG_SCENARIO), *backend, "--quiet", "--trace", trace, env=env)
    try:
        wait_for_line(play, "▶", 40)
        time.sleep(3.0)  # mid-play: actions and speech under way
        robot.proc.kill()
        t0 = time.monotonic()
        _, err = play.communicate(timeout=timeout)
        return play, err, time.monotonic() - t0
    finally:
        finish(play, 5)


@pytest.fixture
def sim_robot_process() -> Iterator[Callable[..., RobotProcess]]:
    """Factory: start sim-robot processes, all terminated at teardown."""
    started: list[RobotProcess] = []

    def start(*args: str, **kw: object) -> RobotProcess:
        rp = start_sim_robot(*args, **kw)  # type: ignore[arg-type]
        started.append(rp)
        return rp

    yield start
    for rp in started:
        if rp.proc.poll() is None:
            rp.proc.kill()
            rp.proc.communicate()
