"""``mentorguide router --listen tcp/127.0.0.1:7447``: the Zenoh router of a fleet.

A Zenoh session in router mode (Zenoh routes; mentorguide writes no routing of its own):
``sim-robot --connect``, controllers (``play --backend zenoh``) and the fleet console
(``mentorguide console --zenoh``) connect to it as clients. Loopback unless
``--allow-remote``; ``--zenoh-config FILE`` (TLS, access control, …) is the base of its
Zenoh configuration, as for play, tour and sim-robot. A line starting with ``ready:``
says it routes.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import re
import signal
from pathlib import Path
from typing import Any

from mentorguide.cli._common import add_zenoh_security_args, fail, warn_remote
from mentorguide.errors import BackendUnavailable, MentorguideError

__all__ = ["endpoint_host", "register"]

_DEFAULT = "tcp/127.0.0.1:7447"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "router",
        help="run the Zenoh router of a fleet (robots, controllers, console connect to it)",
        description=(
            "Run a Zenoh session in router mode until Ctrl-C. Robots: mentorguide sim-robot "
            "--connect ENDPOINT --id NAME; controllers: mentorguide play ... --backend zenoh "
            "--zenoh-endpoint ENDPOINT --robot NAME; console: mentorguide console --zenoh "
            "ENDPOINT. Reference: docs/console.md."
        ),
    )
    parser.add_argument(
        "--listen", default=_DEFAULT, metavar="ENDPOINT", help=f"default {_DEFAULT}"
    )
    add_zenoh_security_args(parser)
    parser.set_defaults(func=_run)


def endpoint_host(endpoint: str) -> str:
    """``tcp/127.0.0.1:7447`` → ``127.0.0.1``; ``tcp/[::1]:7447`` → ``::1``."""
    m = re.match(r"^[a-z]+/(\[[^\]]+\]|[^:/]+)", endpoint)
    if not m:
        raise BackendUnavailable(
            f"router --listen {endpoint!r}: expected an endpoint like {_DEFAULT}"
        )
    return m.group(1).strip("[]")


def _run(args: argparse.Namespace) -> int:
    from mentorguide.console.server import is_loopback

    try:
        host = endpoint_host(args.listen)
        if not is_loopback(host) and not args.allow_remote:
            raise BackendUnavailable(
                f"router --listen {args.listen}: not a loopback address; pass "
                "--allow-remote to listen beyond this machine"
            )
        warn_remote(args, args.listen)  # unless --zenoh-config sets TLS and access control
        return asyncio.run(
            _serve(
                args.listen,
                allow_remote=bool(args.allow_remote),
                config_file=args.zenoh_config,
            )
        )
    except MentorguideError as exc:
        return fail(exc)


async def _serve(
    endpoint: str, *, allow_remote: bool = False, config_file: Path | None = None
) -> int:
    from mentorguide.backends.zenoh import import_zenoh, zenoh_config, zenoh_error_text

    zenoh = import_zenoh()
    config = zenoh_config(
        mode="router", listen=[endpoint], allow_remote=allow_remote, config_file=config_file
    )
    try:
        session: Any = await asyncio.to_thread(zenoh.open, config)
    except Exception as exc:
        hint = f", or check what --zenoh-config {config_file} sets" if config_file else ""
        raise BackendUnavailable(
            f"router: cannot listen on {endpoint} ({zenoh_error_text(exc)}); is another "
            f"router or robot there? Pick a free port: --listen tcp/127.0.0.1:PORT{hint}"
        ) from exc
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(sig, stop.set)
    try:
        print(f"ready: zenoh router on {endpoint} (Ctrl-C to stop)", flush=True)
        await stop.wait()
    finally:
        await asyncio.to_thread(session.close)
    print("router: stopped", flush=True)
    return 0
