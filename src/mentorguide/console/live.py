"""The console attached to a run: its operator commands, for ``play`` and for the tour.

Every channel uses the one command model of :mod:`mentorguide.operator`
(:class:`~mentorguide.operator.OperatorCommand` in, :class:`~mentorguide.operator.CommandResult`
out). A tour consumes commands from its own :class:`~mentorguide.operator.OperatorChannel`
(:func:`tour_handler` submits to it). ``play`` and ``demo`` have no tour, so
:class:`PlayOperator` is their consumer: it applies a command to the
:class:`~mentorguide.player.Player` of the scenario now playing — ``pause``/``resume``
through the player's own pause at a sentence end, ``preempt``/``skip`` cut the scenario
(the next one plays), ``stop`` cuts it and plays no more — and records each applied
command as an ``operator`` event (SPEC §11). A command that does not apply now is
refused with the reason (HTTP 409), and nothing is recorded.
"""

from __future__ import annotations

import asyncio
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from mentorguide.console.server import CommandHandler
from mentorguide.console.server import CommandResult as HttpResult
from mentorguide.operator import CommandResult, OperatorChannel, OperatorCommand
from mentorguide.trace import Trace

__all__ = [
    "PlayOperator",
    "consume_channel",
    "header_for",
    "http_result",
    "start_consumer",
    "tour_handler",
]


def header_for(trace: Trace | None = None, **fields: Any) -> dict[str, Any]:
    """The trace's own header event if it has one, else one made from ``fields``."""
    if trace is not None:
        for e in trace.events[:1]:
            if e.get("event") == "header":
                return dict(e)
    try:
        mg = version("mentorguide")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        mg = "0"
    return {"event": "header", "schema": 2, "mentorguide": mg, **fields}


def http_result(result: CommandResult, event: dict[str, Any] | None = None) -> HttpResult:
    """200 for an accepted command, 409 for one that does not apply now."""
    message = result.message or result.code
    return HttpResult(200 if result.ok else 409, f"{result.code}: {message}", event)


def _command(name: str, exhibit: str | None, source: str) -> OperatorCommand:
    return OperatorCommand(name, source=source, exhibit=exhibit)  # type: ignore[arg-type]


def tour_handler(channel: OperatorChannel) -> CommandHandler:
    """The console's commands for a tour: submitted to the tour's own channel."""

    async def handle(name: str, exhibit: str | None) -> HttpResult:
        return http_result(await channel.submit(_command(name, exhibit, "console")))

    return handle


class PlayOperator:
    """The command consumer of ``play``/``demo``: scenarios played one after another.

    ``attach(player, trace)`` when a scenario starts playing (``play_on``'s
    ``player_ready``); :meth:`apply` and :meth:`handle` run on the player's loop.
    """

    def __init__(self, *, source: str = "console") -> None:
        self.source = source
        self.player: Any = None
        self.trace: Trace | None = None
        self.stopped = False
        self._lock = asyncio.Lock()

    def attach(self, player: Any, trace: Trace | None = None) -> None:
        self.player = player
        self.trace = trace if trace is not None else getattr(player, "trace", None)

    def detach(self) -> None:
        self.player = None

    def _record(self, command: OperatorCommand, result: CommandResult) -> dict[str, Any] | None:
        if self.trace is None:
            return None
        return self.trace.emit("operator", **command.trace_fields(), result=result.code)

    async def apply(self, command: OperatorCommand) -> tuple[CommandResult, dict[str, Any] | None]:
        """Apply one command now; the result, and the ``operator`` event when applied."""
        async with self._lock:
            player = self.player
            playing = player is not None and bool(getattr(player, "playing", False))
            verb = command.verb
            if verb in ("repeat", "goto", "question"):
                return CommandResult("no_tour", f"'{verb}' needs a tour (mentorguide tour)"), None
            if self.stopped:
                return CommandResult("not_applicable", "already stopped"), None
            if not playing:
                return CommandResult("not_applicable", "nothing is playing now"), None
            if verb in ("pause", "resume"):
                result: CommandResult = player.pause() if verb == "pause" else player.resume()
                if not result.ok:
                    return result, None
                return result, self._record(command, result)
            result = CommandResult.accepted("scenario preempted")
            event = self._record(command, result)
            if verb == "stop":
                self.stopped = True
            await player.preempt()
            return result, event

    async def handle(
        self, name: str, exhibit: str | None = None, *, source: str | None = None
    ) -> HttpResult:
        """The console's entry: :meth:`apply`, as an HTTP status."""
        result, event = await self.apply(_command(name, exhibit, source or self.source))
        return http_result(result, event)


async def consume_channel(channel: OperatorChannel, operator: PlayOperator) -> None:
    """Apply every command that arrives on ``channel`` (e.g. from the Zenoh key)."""
    async for pending in channel:
        try:
            result, _ = await operator.apply(pending.command)
        except Exception as exc:  # a bad command must not end the run
            result = CommandResult("not_applicable", f"{type(exc).__name__}: {exc}")
        pending.reply(result)


def start_consumer(channel: OperatorChannel, operator: PlayOperator) -> asyncio.Task[None]:
    """:func:`consume_channel` as a task on the running loop."""
    task = asyncio.get_running_loop().create_task(consume_channel(channel, operator))
    task.add_done_callback(lambda t: t.cancelled() or t.exception())
    return task
