"""``mentorguide console --zenoh ENDPOINT``: one web console for every robot of a fleet.

It joins the fleet's Zenoh router as a client, lists each robot whose liveliness token it
sees, shows each one's trace live and sends the operator's commands to that robot's
controller (``mentorguide/<id>/operator``). Token and address as for ``play --console``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
from pathlib import Path

from mentorguide.cli._common import fail
from mentorguide.cli.replay import add_console_args
from mentorguide.errors import MentorguideError

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "console",
        help="the web console of a fleet: every robot on a Zenoh router",
        description=(
            "Serve the web console for every robot on a Zenoh router: their state live, "
            "and commands to any of them. Reference: docs/console.md."
        ),
    )
    parser.add_argument(
        "--zenoh",
        metavar="ENDPOINT",
        default="tcp/127.0.0.1:7447",
        help="the fleet's router (default tcp/127.0.0.1:7447)",
    )
    parser.add_argument(
        "--tour", type=Path, default=None, help="tour TOML for the room map (default: bundled)"
    )
    add_console_args(parser, default="8765")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    try:
        return asyncio.run(_serve(args))
    except (MentorguideError, OSError) as exc:
        return fail(exc)


async def _serve(args: argparse.Namespace) -> int:
    from mentorguide.console.fleet import FleetWatcher
    from mentorguide.console.server import Console, parse_address
    from mentorguide.console.state import Room
    from mentorguide.player.session import default_tour
    from mentorguide.tour import load_tour

    tour = load_tour(args.tour) if args.tour else default_tour()
    host, port = parse_address(args.console)
    console = Console(token=args.token, title="mentorguide fleet")
    watcher = await FleetWatcher(console, args.zenoh, Room.from_tour(tour)).open()
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    try:
        console.start(host, port, allow_remote=args.allow_remote, warn=_warn)
        print(f"console: {console.url_with_token()}", flush=True)
        print(f"fleet: watching robots on {args.zenoh} (Ctrl-C to stop)", flush=True)
        await stop.wait()
    finally:
        await asyncio.to_thread(console.stop)
        await watcher.aclose()
    return 0


def _warn(text: str) -> None:
    print(text, file=sys.stderr)
