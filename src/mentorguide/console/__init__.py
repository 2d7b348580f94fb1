"""The operator console: the robot live in a browser, its commands, and trace replay.

``pip install 'mentorguide[console]'`` (starlette, uvicorn). :func:`state_at` is the
pure state-at-time function behind both the live page and replay; :class:`Console`
serves it (docs/console.md).
"""

from __future__ import annotations

from mentorguide.console.server import (
    COMMANDS,
    DEFAULT_PORT,
    TOKEN_ENV,
    CommandHandler,
    CommandResult,
    Console,
    ConsoleError,
    RobotFeed,
    is_loopback,
    parse_address,
    replay_feed,
)
from mentorguide.console.state import LANE_SECONDS, Room, TraceIndex, reason_in_words, state_at

__all__ = [
    "COMMANDS",
    "DEFAULT_PORT",
    "LANE_SECONDS",
    "TOKEN_ENV",
    "CommandHandler",
    "CommandResult",
    "Console",
    "ConsoleError",
    "RobotFeed",
    "Room",
    "TraceIndex",
    "is_loopback",
    "parse_address",
    "reason_in_words",
    "replay_feed",
    "state_at",
]
