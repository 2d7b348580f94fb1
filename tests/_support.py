"""Real ``mentorguide`` processes for tests: start one, wait for a line it prints, stop it.

Shared by every test that runs the CLI as a real process (signals, exit codes, a robot
and its controller in two processes, a console on a real port), so that each waits and
cleans up the same way: bounded waits, the child's stderr in the failure message.
"""

from __future__ import annotations

import json
import os
import queue
import random
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from mentorguide.errors import BackendUnavailable

MAIN = "import sys; from mentorguide.cli import main; sys.exit(main())"
"""``python -c MAIN ARGS``: the ``mentorguide`` command, run by this test's interpreter."""


def _ephemeral_low() -> int:
    """The lowest port the OS hands out by itself (Linux: ip_local_port_range)."""
    try:
        return int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def free_port() -> int:
    """A loopback TCP port that is free now, for a child process to listen on.

    Drawn at random below the ephemeral range: a port the OS picked (bind to 0) can be
    handed out again, to any outgoing connection on the machine, before the child binds
    it (CI saw a sim-robot refused its port so while another suite ran)."""
    low = _ephemeral_low()
    for _ in range(200):
        port = random.randrange(20000, low) if low > 21000 else random.randrange(1024, 65536)
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    raise AssertionError("no free loopback port found in 200 tries")


def zenoh_endpoint() -> str:
    """A Zenoh endpoint on a free loopback port."""
    return f"tcp/127.0.0.1:{free_port()}"


def ros_unavailable() -> str | None:
    """Why the ROS tests cannot run here (no rospy, no master), or None."""
    try:
        from mentorguide.backends.ros import check_master

        check_master(1.0)
    except BackendUnavailable as exc:
        return str(exc)
    return None


def ros_marks(why: str | None = None) -> list[pytest.MarkDecorator]:
    """A ROS test module's marks: ``ros``, skipped with the reason when ROS cannot run here
    (``why``, else :func:`ros_unavailable`), rospy's DeprecationWarnings (notifyAll) ignored."""
    why = why if why is not None else ros_unavailable()
    return [
        pytest.mark.ros,
        pytest.mark.skipif(why is not None, reason=f"ROS: {why}"),
        pytest.mark.filterwarnings("ignore::DeprecationWarning"),
    ]


ROS_ENV = {
    "ROS_HOME": os.environ.get("ROS_HOME", "/tmp/mentorguide-ros"),
    "ROS_LOG_DIR": os.environ.get("ROS_LOG_DIR", "/tmp/mentorguide-ros/log"),
}
"""Where rospy in a child process keeps its logs (CI points both into the checkout)."""


def spawn(
    *args: str,
    env: dict[str, str] | None = None,
    cwd: object = None,
    stdin: int | None = None,
    inherit_env: bool = True,
) -> subprocess.Popen[str]:
    """``mentorguide ARGS`` as a child process, unbuffered, its output piped as text.

    ``env`` is added to this process's environment (or used alone with
    ``inherit_env=False``)."""
    base = dict(os.environ) if inherit_env else {}
    return subprocess.Popen(
        [sys.executable, "-c", MAIN, *args],
        stdin=stdin,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,  # type: ignore[arg-type]
        env={**base, "PYTHONUNBUFFERED": "1", **(env or {})},
    )


def wait_for_line(proc: subprocess.Popen[str], prefix: str, timeout: float = 30.0) -> str:
    """The first stdout line of ``proc`` that starts with ``prefix``; on timeout or exit the
    process is killed and the test fails with its stderr.

    The lines are read by a thread: ``select`` on the pipe would miss a line that an earlier
    ``readline`` already took into the file's buffer (two lines printed at once). The
    thread stops at the line it was waiting for, so what follows stays for the caller."""
    assert proc.stdout is not None
    stdout = proc.stdout
    lines: queue.Queue[str] = queue.Queue()

    def read() -> None:
        while True:
            line = stdout.readline()
            lines.put(line)
            if not line or line.startswith(prefix):
                return

    threading.Thread(target=read, daemon=True).start()
    deadline = time.monotonic() + timeout
    while True:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            break
        if line.startswith(prefix):
            return line
        if not line:
            break
    proc.kill()
    _, err = proc.communicate()
    raise AssertionError(
        f"{proc.args[3:]} never printed {prefix!r} within {timeout} s; stderr:\n{err}"
    )


def finish(proc: subprocess.Popen[str], timeout: float) -> tuple[str, str]:
    """Wait for ``proc`` to exit and return (stdout, stderr); killed if it does not."""
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def jsonl(path: Path) -> list[dict[str, Any]]:
    """The records of a JSON-lines file (a trace as written, without the reader's checks)."""
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]
