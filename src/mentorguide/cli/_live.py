"""``--foxglove [PORT]``: the one hook ``play``, ``demo`` and ``tour`` share to stream live.

A command adds the flag with :func:`add_foxglove_arg`, opens the server with
:func:`open_foxglove` around its run (nothing when the flag is absent) and attaches each
trace it makes to the server it got: a trace sink, so the run itself is unchanged.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import AsyncIterator

from mentorguide.export.live import DEFAULT_PORT, FoxgloveLive
from mentorguide.export.model import room_from_tour
from mentorguide.profile import Profile
from mentorguide.tour import Tour

__all__ = ["add_foxglove_arg", "open_foxglove"]


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a port number (got {text!r}); give the file before --foxglove, "
            "or a port after it"
        ) from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port 0..65535 (got {value})")
    return value


def add_foxglove_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--foxglove",
        nargs="?",
        type=_port,
        const=DEFAULT_PORT,
        default=None,
        metavar="PORT",
        help=f"stream live to the Foxglove app: a WebSocket server on 127.0.0.1:PORT "
        f"(default {DEFAULT_PORT}; needs pip install 'mentorguide[export]'); see docs/export.md",
    )


@contextlib.asynccontextmanager
async def open_foxglove(
    port: int | None, profile: Profile, tour: Tour
) -> AsyncIterator[FoxgloveLive | None]:
    """The live server for ``--foxglove PORT`` (None without the flag), closed after."""
    if port is None:
        yield None
        return
    live = FoxgloveLive(
        port=port, room=room_from_tour(tour), agents=tuple(a.name for a in profile.agents)
    ).start()
    print(
        f"foxglove: live on {live.url} (Foxglove app: Open connection → Foxglove WebSocket)",
        file=sys.stderr,
    )
    try:
        yield live
    finally:
        live.close()
