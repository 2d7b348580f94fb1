"""``mentorguide replay TRACE``: replay a trace in the browser console.

The page shows the trace at the scrubbed time exactly (the robot drawing, the room map,
the sentence and its word, the lanes, the log), plays it at 1×, 2× or 4×, and plays the
speech audio in sync when given the WAV that ``--speech espeak --wav`` wrote. ``--at T``
prints the state at trace time T as JSON instead (the same function the page asks).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from mentorguide.cli._common import fail
from mentorguide.errors import MentorguideError

__all__ = ["add_console_args", "register", "serve_until_interrupted"]


def add_console_args(parser: argparse.ArgumentParser, *, default: str | None) -> None:
    """``--console [HOST:]PORT``, ``--allow-remote``, ``--token``."""
    parser.add_argument(
        "--console",
        metavar="[HOST:]PORT",
        default=default,
        help="serve the web console here (loopback unless --allow-remote; "
        + (f"default {default})" if default else "e.g. 8765)"),
    )
    if "--allow-remote" not in parser._option_string_actions:  # Zenoh commands have it too
        parser.add_argument(
            "--allow-remote",
            action="store_true",
            help="let the console listen on a non-loopback address (prints a warning)",
        )
    parser.add_argument(
        "--token",
        default=None,
        help="the console's token (default: $MENTORGUIDE_TOKEN, else a random one, printed)",
    )


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "replay",
        help="replay a trace in the browser (scrubber, 1×/2×/4×, audio in sync)",
        description=(
            "Serve the web console for one trace: the robot, the room, the speech and the "
            "lanes at any time of the run. Reference: docs/console.md."
        ),
    )
    parser.add_argument("trace", metavar="TRACE", type=Path, help="a JSONL trace file")
    parser.add_argument(
        "--wav", type=Path, default=None, help="the run's speech audio (from --speech espeak --wav)"
    )
    parser.add_argument(
        "--tour", type=Path, default=None, help="tour TOML for the room map (default: bundled)"
    )
    parser.add_argument(
        "--at", type=float, default=None, metavar="T", help="print the state at T s as JSON, exit"
    )
    add_console_args(parser, default="8765")
    parser.set_defaults(func=_run)


def serve_until_interrupted(console: Any, thread_done: threading.Event | None = None) -> None:
    """Block until Ctrl-C or SIGTERM, then stop the console."""
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.is_set() and (thread_done is None or not thread_done.is_set()):
            stop.wait(0.25)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        console.stop()


def _run(args: argparse.Namespace) -> int:
    from mentorguide.console.state import Room, state_at
    from mentorguide.player.session import default_tour
    from mentorguide.tour import load_tour
    from mentorguide.trace import read_trace

    try:
        if not args.trace.is_file():
            print(
                f"mentorguide replay: error: {args.trace}: no such file; give a JSONL trace "
                "(e.g. from mentorguide play --trace run.jsonl)",
                file=sys.stderr,
            )
            return 2
        events = read_trace(args.trace)
        tour = load_tour(args.tour) if args.tour else default_tour()
        if args.wav is not None and not args.wav.is_file():
            print(f"mentorguide replay: error: --wav {args.wav}: no such file", file=sys.stderr)
            return 2
    except ValueError as exc:
        print(f"mentorguide replay: error: {exc}", file=sys.stderr)
        return 2
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    room = Room.from_tour(tour)
    if args.at is not None:
        print(json.dumps(state_at(events, args.at, room, robot="replay"), ensure_ascii=False))
        return 0
    from mentorguide.console.server import Console, ConsoleError, parse_address, replay_feed

    try:
        host, port = parse_address(args.console)
        console = Console(token=args.token, mode="replay", audio=args.wav, title=args.trace.name)
        console.add_feed(replay_feed(events, room, robot="replay", title=args.trace.name))
        console.start(host, port, allow_remote=args.allow_remote, warn=_warn)
    except ConsoleError as exc:
        return fail(exc)
    end = max((float(e["t"]) for e in events if "t" in e), default=0.0)
    print(f"mentorguide replay: {args.trace} ({len(events)} events, {end:.1f} s)", flush=True)
    print(f"console: {console.url_with_token()}  (Ctrl-C to stop)", flush=True)
    serve_until_interrupted(console)
    return 0


def _warn(text: str) -> None:
    print(text, file=sys.stderr)
