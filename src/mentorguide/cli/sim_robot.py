"""``mentorguide sim-robot``: the simulated robot served as its own process, over Zenoh or ROS.

The very same :class:`~mentorguide.backends.sim.SimRobot` as in-process, in real time,
until SIGINT/SIGTERM; sessions are closed cleanly on the way out. A line starting with
``ready:`` on stdout says the robot can be driven (scripts and tests wait for it).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
from typing import Any

from mentorguide.backends.sim import Fault, SimRobot
from mentorguide.cli._common import (
    add_profile_args,
    add_zenoh_security_args,
    fail,
    load_profile_and_tour,
    warn_remote,
    zenoh_security_options,
)
from mentorguide.errors import MentorguideError
from mentorguide.protocols import SpeechEngine

__all__ = ["parse_fault", "register"]

_DEFAULT_ZENOH = "tcp/127.0.0.1:7447"


def register(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "sim-robot",
        help="serve the simulated robot over Zenoh or ROS (a separate robot process)",
        description=(
            "Serve the simulated robot over middleware, in real time, until Ctrl-C. "
            "Controllers connect with: mentorguide play ... --backend zenoh "
            "--zenoh-endpoint ENDPOINT (or --backend ros)."
        ),
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--zenoh",
        metavar="ENDPOINT",
        nargs="?",
        const=_DEFAULT_ZENOH,
        help=f"listen on this zenoh endpoint (default {_DEFAULT_ZENOH}); a non-loopback "
        "one needs --allow-remote",
    )
    where.add_argument(
        "--connect",
        metavar="ENDPOINT",
        help="connect to a zenoh router there as a client (a fleet: mentorguide router)",
    )
    where.add_argument(
        "--ros", action="store_true", help="serve MENTOR-1's ROS 1 interfaces (ROS_MASTER_URI)"
    )
    add_profile_args(p)
    add_zenoh_security_args(p)
    p.add_argument(
        "--robot",
        "--id",
        dest="robot",
        default=None,
        help="robot id in key names (default: from profile); a fleet gives each robot its own",
    )
    p.add_argument(
        "--base-speed",
        type=float,
        default=None,
        help="the base's speed for navigation, m/s (default: the --tour's, else 0.4; "
        "a Zenoh controller sends the tour's own, ROS move_base carries none)",
    )
    p.add_argument(
        "--base-turn-rate",
        type=float,
        default=None,
        help="the base's turn rate, deg/s (default: the --tour's, else 45)",
    )
    p.add_argument(
        "--speech",
        default="model",
        choices=("model", "espeak"),
        help="the robot's speech engine (default: the timing model, silent)",
    )
    p.add_argument(
        "--speech-speed",
        type=float,
        default=1.0,
        help="speed factor of the timing-model voice (2 = twice as fast; for quick tests)",
    )
    p.add_argument(
        "--progress-interval", type=float, default=0.1, help="seconds between progress reports"
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND[:MATCH[:FACTOR]]",
        help="inject a fault: fail|hang|slow, on an agent or command kind (repeatable)",
    )
    p.set_defaults(func=_run)


def parse_fault(text: str) -> Fault:
    """``hang:left_arm``, ``slow:anim:3``, ``fail`` → a :class:`Fault`."""
    parts = text.split(":")
    kind = parts[0]
    if kind not in ("fail", "hang", "slow"):
        raise ValueError(f"--fault {text!r}: kind must be fail, hang or slow (got {kind!r})")
    match = parts[1] if len(parts) > 1 and parts[1] else None
    factor = float(parts[2]) if len(parts) > 2 else 3.0
    return Fault(kind, match=match, factor=factor)  # type: ignore[arg-type]


def _run(args: argparse.Namespace) -> int:
    try:
        profile, _tour = load_profile_and_tour(args)
        faults = [parse_fault(f) for f in args.fault]
    except (MentorguideError, ValueError) as exc:
        print(f"mentorguide: error: {exc}", file=sys.stderr)
        return 2
    speed = args.base_speed or (_tour.base_speed if _tour is not None else 0.4)
    turn_rate = args.base_turn_rate or (_tour.base_turn_rate if _tour is not None else 45.0)
    start = _tour.start_pose if _tour is not None else None
    robot = SimRobot(
        profile,
        faults=faults,
        progress_interval=args.progress_interval,
        base=(start.x, start.y, start.heading) if start is not None else (0.0, 0.0, 0.0),
        base_speed=speed,
        base_turn_rate=turn_rate,
    )
    try:
        return asyncio.run(_serve(args, robot))
    except MentorguideError as exc:
        return fail(exc)


async def _serve(args: argparse.Namespace, robot: SimRobot) -> int:
    from mentorguide.clock import RealClock
    from mentorguide.player.speech import open_speech

    speech: SpeechEngine
    if args.speech == "model":
        from mentorguide.player.speech import TimingModel

        speech = TimingModel(RealClock(), speed=args.speech_speed)
    else:
        speech = open_speech(args.speech, RealClock())
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    server: Any
    if args.zenoh is not None or args.connect is not None:
        from mentorguide.backends.zenoh_server import ZenohRobotServer

        endpoint = args.connect or args.zenoh
        warn_remote(args, endpoint)
        server = ZenohRobotServer(
            robot,
            speech,
            endpoint=endpoint,
            robot_id=args.robot,
            connect=bool(args.connect),
            **zenoh_security_options(args),
        )
        how = "router" if args.connect else "zenoh"
        where = f"{how} {endpoint} as {server.keys.root}"
    else:
        from mentorguide.backends.ros_server import RosRobotServer

        server = RosRobotServer(robot, speech, namespace=args.robot, allow_remote=args.allow_remote)
        where = f"ROS master {server.master_uri} under {server.namespace or '/'}"
    async with server:
        print(f"ready: simulated {robot.profile.name} on {where} (Ctrl-C to stop)", flush=True)
        await stop.wait()
    print("sim-robot: stopped, sessions closed", flush=True)
    return 0
