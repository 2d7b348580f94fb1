"""Middleware threads → asyncio: the one way callbacks reach the event loop.

Zenoh and rospy call back on their own threads. Nothing in mentorguide touches asyncio
objects from such a thread; it hands the call to the loop with
``loop.call_soon_threadsafe``. A loop that has already closed (process shutting down)
drops the call instead of raising in the middleware's thread.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable
from typing import Any

__all__ = ["LoopBridge"]


class LoopBridge:
    """Posts calls from any thread into one event loop (the one running at creation)."""

    def __init__(self, loop: asyncio.AbstractEventLoop | None = None) -> None:
        self.loop = loop if loop is not None else asyncio.get_running_loop()

    def call(self, fn: Callable[..., Any], *args: Any) -> None:
        """Run ``fn(*args)`` soon on the loop; a no-op once the loop is closed."""
        if self.loop.is_closed():
            return
        with contextlib.suppress(RuntimeError):  # closed between the check and the call
            self.loop.call_soon_threadsafe(fn, *args)
