"""``mentorguide watch``: print the trace a controller publishes over Zenoh, live.

A second process (or machine, with a non-loopback endpoint) connects to the robot's
endpoint and prints every trace event as one JSON line, until Ctrl-C or, with
``--until-done``, until the scenario's ``done`` event.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import signal
import sys
from pathlib import Path
from typing import Any

from mentorguide.cli._common import add_zenoh_security_args, warn_remote
from mentorguide.errors import MentorguideError

__all__ = ["register", "watch"]

_DEFAULT_ZENOH = "tcp/127.0.0.1:7447"


def register(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "watch",
        help="print the live trace published over Zenoh (JSON lines)",
        description="Print every trace event a controller publishes for a robot, as JSON lines.",
    )
    p.add_argument(
        "--zenoh-endpoint", default=_DEFAULT_ZENOH, help=f"the robot's endpoint ({_DEFAULT_ZENOH})"
    )
    p.add_argument("--robot", default="mentor_1", help="robot id (default mentor_1)")
    p.add_argument("--until-done", action="store_true", help="exit after the 'done' event")
    add_zenoh_security_args(p)
    p.set_defaults(func=_run)


async def watch(
    endpoint: str,
    robot: str,
    *,
    until_done: bool = False,
    config_file: str | Path | None = None,
    allow_remote: bool = False,
) -> int:
    """Print events until ``done`` (with ``until_done``) or SIGINT/SIGTERM; exit code."""
    from mentorguide.backends.zenoh import watch_trace

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)

    async def follow() -> None:
        # aclosing: leaving the loop must close the generator (and its Zenoh session)
        # now; left to the garbage collector, 3.12+ keeps the session's non-daemon
        # thread, and so the process, alive after `done`.
        events_of = watch_trace(
            endpoint, robot=robot, config_file=config_file, allow_remote=allow_remote
        )
        async with contextlib.aclosing(events_of) as events:
            async for event in events:
                print(json.dumps(event, ensure_ascii=False), flush=True)
                if until_done and event.get("event") == "done":
                    return

    follower = asyncio.create_task(follow())
    stopper = asyncio.create_task(stop.wait())
    done, _ = await asyncio.wait({follower, stopper}, return_when=asyncio.FIRST_COMPLETED)
    for task in (follower, stopper):
        if task not in done:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
    if follower in done:
        follower.result()  # re-raise BackendUnavailable and the like
    return 0


def _run(args: argparse.Namespace) -> int:
    try:
        warn_remote(args, args.zenoh_endpoint)
        return asyncio.run(
            watch(
                args.zenoh_endpoint,
                args.robot,
                until_done=args.until_done,
                config_file=args.zenoh_config,
                allow_remote=args.allow_remote,
            )
        )
    except MentorguideError as exc:
        print(f"mentorguide: error: {exc}", file=sys.stderr)
        return 2
