"""``mentorguide watch`` in its own process prints the trace this process publishes."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
from collections.abc import Callable

import pytest

pytest.importorskip("zenoh", reason="eclipse-zenoh is not installed")

from mentorguide.backends import open_backend, publish_trace
from mentorguide.profile import Profile
from mentorguide.trace import Trace

from .conftest import RobotProcess, free_port

pytestmark = pytest.mark.zenoh


async def test_watch_prints_published_events_until_done(
    profile: Profile, sim_robot_process: Callable[..., RobotProcess]
) -> None:
    ep = f"tcp/127.0.0.1:{free_port()}"
    sim_robot_process("--zenoh", ep)
    code = (
        "import asyncio, sys; from mentorguide.cli.watch import watch; "
        f"sys.exit(asyncio.run(watch({ep!r}, 'mentor_1', until_done=True)))"
    )
    watcher = await asyncio.create_subprocess_exec(
        sys.executable, "-c", code, stdout=subprocess.PIPE
    )
    assert watcher.stdout is not None
    lines: list[dict[str, object]] = []
    try:
        async with asyncio.timeout(20), open_backend("zenoh", profile, endpoint=ep) as robot:
            trace = Trace(clock=lambda: 1.0)
            publish_trace(robot, trace)

            async def hello_until_heard() -> None:
                while not lines:
                    trace.emit("speech_start")
                    await asyncio.sleep(0.2)
                trace.emit("done")

            sender = asyncio.create_task(hello_until_heard())
            while (line := await watcher.stdout.readline()) != b"":
                lines.append(json.loads(line))
            await sender
            assert await watcher.wait() == 0
    finally:
        if watcher.returncode is None:
            watcher.kill()
            await watcher.wait()
    assert lines[0] == {"t": 1.0, "event": "speech_start"}
    assert lines[-1]["event"] == "done"
