"""Operator commands from the terminal's keys and from the Zenoh key (SPEC §11).

:class:`KeyReader` reads single keys while the live view runs (``p`` pause, ``r`` resume,
``s`` skip, ``R`` repeat, ``g`` goto — then type the exhibit id and Enter — ``q`` stop,
``?`` question — then type ``[#ID|N] TEXT`` and Enter, as a listener asked it)
and queues them on the tour's :class:`~mentorguide.operator.OperatorChannel`.
:func:`subscribe_operator` listens on ``mentorguide/<robot_id>/operator`` when the robot
is reached over Zenoh, and publishes each result on ``…/operator/result``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import sys
from collections.abc import Callable
from typing import Any, TextIO

from mentorguide.errors import OperatorCommandError
from mentorguide.operator import (
    CommandResult,
    CommandSource,
    OperatorChannel,
    OperatorCommand,
    parse_command,
    parse_json_command,
)

__all__ = ["KEYS", "KeyReader", "subscribe_operator"]

KEYS: dict[str, str] = {"p": "pause", "r": "resume", "s": "skip", "R": "repeat", "q": "stop"}
"""Single keys and the command each sends (``g`` starts a goto prompt)."""


class KeyReader:
    """Keys of a terminal → operator commands; a no-op when stdin is not a terminal."""

    HELP = "keys: p pause · r resume · s skip · R repeat · g goto · ? question · q stop"

    def __init__(
        self, channel: OperatorChannel, *, view: Any = None, stream: TextIO | None = None
    ) -> None:
        self.channel = channel
        self.view = view
        self.stream = stream or sys.stdin
        self._fd: int | None = None
        self._saved: Any = None
        self._goto: str | None = None
        self._ask: str | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    def __enter__(self) -> KeyReader:
        try:
            fd = self.stream.fileno()
            if not os.isatty(fd):
                return self
            import termios
            import tty

            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd)
        except (OSError, ValueError, ImportError, AttributeError):
            return self
        self._fd = fd
        self._loop = asyncio.get_running_loop()
        self._loop.add_reader(fd, self._on_key)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is None:
            return
        import termios

        if self._loop is not None:
            self._loop.remove_reader(self._fd)
        with contextlib.suppress(OSError):
            termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
        self._fd = None

    def _on_key(self) -> None:
        assert self._fd is not None
        try:
            ch = os.read(self._fd, 1).decode(errors="ignore")
        except OSError:
            return
        self.feed(ch)

    def feed(self, ch: str) -> OperatorCommand | None:
        """Handle one key (also for tests); returns the command it queued, if any."""
        if self._ask is not None:
            return self._feed_question(ch)
        if self._goto is not None:
            if ch in ("\r", "\n"):
                target, self._goto = self._goto.strip(), None
                self._say("")
                if target:
                    return self._send(OperatorCommand("goto", "keys", exhibit=target))
            elif ch == "\x1b":
                self._goto = None
                self._say("goto cancelled")
            elif ch in ("\x7f", "\b"):
                self._goto = self._goto[:-1]
                self._say(f"goto: {self._goto}▏")
            elif ch.isprintable():
                self._goto += ch
                self._say(f"goto: {self._goto}▏")
            return None
        if ch == "?":
            self._ask = ""
            self._say("question: [#ID or listener number] the question, Enter (Esc cancels)")
            return None
        if ch == "g":
            self._goto = ""
            self._say("goto: type an exhibit id, Enter (Esc cancels)")
            return None
        verb = KEYS.get(ch)
        if verb is None:
            return None
        return self._send(OperatorCommand(verb, "keys"))  # type: ignore[arg-type]

    def _feed_question(self, ch: str) -> OperatorCommand | None:
        assert self._ask is not None
        if ch in ("\r", "\n"):
            text, self._ask = self._ask.strip(), None
            self._say("")
            if not text:
                return None
            try:
                command = parse_command(f"question {text}", source="keys")
            except OperatorCommandError as exc:
                self._say(str(exc))
                return None
            return self._send(command)
        if ch == "\x1b":
            self._ask = None
            self._say("question cancelled")
        elif ch in ("\x7f", "\b"):
            self._ask = self._ask[:-1]
            self._say(f"question: {self._ask}▏")
        elif ch.isprintable():
            self._ask += ch
            self._say(f"question: {self._ask}▏")
        return None

    def _send(self, command: OperatorCommand) -> OperatorCommand:
        future = self.channel.submit_nowait(command)

        def done(f: asyncio.Future[CommandResult]) -> None:
            if not f.cancelled():
                result = f.result()
                self._say(
                    f"{command.render()}: {result.code}{' — ' + result.message if result.message else ''}"
                )

        future.add_done_callback(done)
        return command

    def _say(self, text: str) -> None:
        if self.view is not None:
            self.view.notice = text


def _relayed_source(text: bytes) -> CommandSource:
    """``console`` when the web console relayed the command over the key, else ``zenoh``."""
    try:
        data = json.loads(text)
    except (ValueError, UnicodeDecodeError):
        return "zenoh"
    return "console" if isinstance(data, dict) and data.get("source") == "console" else "zenoh"


def subscribe_operator(actuator: Any, channel: OperatorChannel) -> Callable[[], None] | None:
    """Listen on ``mentorguide/<robot_id>/operator`` (JSON commands) when ``actuator`` is
    a Zenoh robot; returns the function that ends the subscription, else ``None``."""
    session = getattr(actuator, "session", None)
    keys = getattr(actuator, "keys", None)
    root = getattr(keys, "root", None)
    if session is None or not isinstance(root, str):
        return None
    loop = asyncio.get_running_loop()
    result_key = f"{root}/operator/result"

    def publish(payload: dict[str, Any]) -> None:
        with contextlib.suppress(Exception):
            session.put(result_key, json.dumps(payload).encode())

    def on_command(text: bytes) -> None:
        try:
            command = parse_json_command(text, source=_relayed_source(text))
        except OperatorCommandError as exc:
            publish({"result": "invalid", "ok": False, "message": str(exc)})
            return
        future = channel.submit_nowait(command)

        def done(f: asyncio.Future[CommandResult]) -> None:
            if not f.cancelled():
                publish({"command": command.to_json(), **f.result().to_json()})

        future.add_done_callback(done)

    def on_sample(sample: Any) -> None:  # a zenoh thread
        data = sample.payload.to_bytes()
        loop.call_soon_threadsafe(on_command, data)

    subscriber = session.declare_subscriber(f"{root}/operator", on_sample)

    def unsubscribe() -> None:
        with contextlib.suppress(Exception):
            subscriber.undeclare()

    return unsubscribe
