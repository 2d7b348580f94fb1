"""Operator commands (SPEC §11): one typed model for every channel that steers a tour.

A person (or a script) steers a running tour with a handful of commands — ``pause``,
``resume``, ``skip``, ``repeat``, ``goto ID``, ``stop`` — and, from the audience and
console work, ``question [PERSON] TEXT`` and ``preempt``. They arrive from the live
view's keys, a timed script (``--operator "T COMMAND"``), a Zenoh key
(``mentorguide/<robot_id>/operator``, JSON) or the web console, and all of them become
the same :class:`OperatorCommand`, tagged with its :data:`CommandSource`.

The tour consumes them from an :class:`OperatorChannel`: a source calls
:meth:`OperatorChannel.submit` and gets a :class:`CommandResult` back once the tour has
decided (``accepted``, or a clear refusal such as ``not_paused`` — the console answers
HTTP 409 for a refusal, see :attr:`CommandResult.conflict`). A bad command is a
:class:`~mentorguide.errors.OperatorCommandError` naming what was expected, never a crash
of the tour.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import json
import math
from collections.abc import AsyncIterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from mentorguide.errors import OperatorCommandError

__all__ = [
    "COMMAND_SOURCES",
    "VERBS",
    "CommandResult",
    "CommandSource",
    "OperatorChannel",
    "OperatorCommand",
    "PendingCommand",
    "ResultCode",
    "Verb",
    "parse_command",
    "parse_json_command",
    "parse_script_entry",
]

Verb = Literal["pause", "resume", "skip", "repeat", "goto", "stop", "question", "preempt"]
VERBS: tuple[str, ...] = get_args(Verb)
"""Every command verb, in the order docs/tour.md lists them."""

CommandSource = Literal["keys", "script", "zenoh", "console"]
COMMAND_SOURCES: tuple[str, ...] = get_args(CommandSource)
"""Where a command came from: live-view keys, ``--operator`` script, Zenoh key, web console."""

ResultCode = Literal[
    "accepted",
    "not_paused",
    "already_paused",
    "not_applicable",
    "unknown_exhibit",
    "no_tour",
]
"""``accepted``, or why not: ``not_paused`` (resume while speaking), ``already_paused``,
``not_applicable`` (the command means nothing now, e.g. pause during the outro's end),
``unknown_exhibit`` (goto an id the tour lacks), ``no_tour`` (no tour is consuming)."""

_ARGS_NONE = frozenset({"pause", "resume", "skip", "repeat", "stop", "preempt"})


@dataclass(frozen=True, slots=True)
class OperatorCommand:
    """One operator command. ``exhibit`` is goto's target; ``person`` and ``text`` are a
    question's; ``at`` is the tour time (seconds) of a scripted command."""

    verb: Verb
    source: CommandSource = "script"
    exhibit: str | None = None
    person: str | None = None
    text: str | None = None
    at: float | None = None

    def render(self) -> str:
        """The command as an operator types it: ``goto soft_gripper``, ``question 2 Why?``."""
        if self.verb == "goto":
            return f"goto {self.exhibit}"
        if self.verb == "question":
            person = f"{self.person} " if self.person is not None else ""
            return f"question {person}{self.text or ''}".rstrip()
        return self.verb

    def to_json(self) -> dict[str, Any]:
        """The Zenoh/console JSON form (``None`` fields left out)."""
        out: dict[str, Any] = {"command": self.verb}
        for key in ("exhibit", "person", "text", "at"):
            value = getattr(self, key)
            if value is not None:
                out[key] = value
        return out

    def trace_fields(self) -> dict[str, Any]:
        """Fields of the tour trace's ``operator`` event."""
        out: dict[str, Any] = {"command": self.render(), "verb": self.verb, "source": self.source}
        if self.exhibit is not None:
            out["exhibit_target"] = self.exhibit
        return out


@dataclass(frozen=True, slots=True)
class CommandResult:
    """What the tour made of a command: ``code`` and a sentence for a person."""

    code: ResultCode
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.code == "accepted"

    @property
    def conflict(self) -> bool:
        """A well-formed command that does not fit the tour's state (HTTP 409)."""
        return not self.ok

    @classmethod
    def accepted(cls, message: str = "") -> CommandResult:
        return cls("accepted", message)

    def to_json(self) -> dict[str, Any]:
        return {"result": self.code, "ok": self.ok, "message": self.message}


def parse_command(text: str, *, source: CommandSource = "script") -> OperatorCommand:
    """``"goto soft_gripper"`` → :class:`OperatorCommand`; case and spaces are forgiven.

    ``question`` takes an optional person (a listener index or tracked id: one token of
    digits, or ``#ID``/``@ID``) and then the question text.
    """
    words = text.strip().split(maxsplit=1)
    if not words:
        raise OperatorCommandError(
            f"operator command from {source}: empty; expected one of {', '.join(VERBS)}"
        )
    verb = words[0].lower()
    rest = words[1].strip() if len(words) > 1 else ""
    if verb not in VERBS:
        raise OperatorCommandError(
            f"operator command {text.strip()!r} from {source}: unknown command {verb!r}; "
            f"expected one of {', '.join(VERBS)} (goto takes an exhibit id)"
        )
    if verb in _ARGS_NONE:
        if rest:
            raise OperatorCommandError(
                f"operator command {text.strip()!r} from {source}: {verb!r} takes no "
                f"argument (got {rest!r})"
            )
        return OperatorCommand(verb, source)  # type: ignore[arg-type]
    if verb == "goto":
        if not rest or len(rest.split()) != 1:
            raise OperatorCommandError(
                f"operator command {text.strip()!r} from {source}: goto takes one exhibit "
                "id, e.g. 'goto soft_gripper'"
            )
        return OperatorCommand("goto", source, exhibit=rest)
    # question [PERSON] TEXT
    person: str | None = None
    parts = rest.split(maxsplit=1)
    if len(parts) == 2 and (parts[0].isdigit() or parts[0][:1] in ("#", "@")):
        person, rest = parts[0].lstrip("#@"), parts[1]
    if not rest:
        raise OperatorCommandError(
            f"operator command {text.strip()!r} from {source}: question needs the text "
            "that was asked, e.g. 'question 2 How heavy is it?'"
        )
    return OperatorCommand("question", source, person=person, text=rest)


def parse_script_entry(entry: str) -> OperatorCommand:
    """``"12.5 pause"`` (tour seconds, then the command) → a scripted command with ``at``."""
    parts = entry.strip().split(maxsplit=1)
    try:
        at = float(parts[0]) if parts else math.nan
    except ValueError:
        at = math.nan
    if not (math.isfinite(at) and at >= 0) or len(parts) < 2:
        raise OperatorCommandError(
            f"--operator {entry!r}: expected 'T COMMAND' with T the tour time in seconds "
            "(>= 0), e.g. --operator '12 pause' --operator '20 resume'"
        )
    command = parse_command(parts[1], source="script")
    return OperatorCommand(
        command.verb, "script", command.exhibit, command.person, command.text, at=at
    )


def parse_json_command(
    payload: bytes | str | Mapping[str, Any], *, source: CommandSource = "zenoh"
) -> OperatorCommand:
    """The JSON form: ``{"command": "goto", "exhibit": "soft_gripper"}`` or the typed line
    ``{"command": "goto soft_gripper"}``; ``question`` takes ``person`` and ``text``."""
    data: Any = payload
    if isinstance(payload, bytes | str):
        try:
            data = json.loads(payload)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise OperatorCommandError(
                f"operator command from {source}: not JSON ({exc}); expected e.g. "
                '{"command": "pause"}'
            ) from None
    if not isinstance(data, Mapping) or not isinstance(data.get("command"), str):
        raise OperatorCommandError(
            f"operator command from {source}: expected a JSON object with a 'command' "
            f'string, e.g. {{"command": "goto", "exhibit": "soft_gripper"}} (got {data!r:.80})'
        )
    line = str(data["command"])
    extra = [line]
    for key in ("exhibit", "person"):
        value = data.get(key)
        if value is not None:
            if not isinstance(value, str | int) or isinstance(value, bool):
                raise OperatorCommandError(
                    f"operator command from {source}: '{key}' must be a string (got {value!r})"
                )
            extra.append(str(value) if key != "person" else f"#{value}")
    text = data.get("text")
    if text is not None:
        if not isinstance(text, str):
            raise OperatorCommandError(
                f"operator command from {source}: 'text' must be a string (got {text!r})"
            )
        extra.append(text)
    return parse_command(" ".join(extra), source=source)


@dataclass(slots=True)
class PendingCommand:
    """A command waiting for the tour's decision; the consumer calls :meth:`reply` once."""

    command: OperatorCommand
    future: asyncio.Future[CommandResult] = field(repr=False)

    def reply(self, result: CommandResult) -> None:
        if not self.future.done():
            self.future.set_result(result)


class OperatorChannel:
    """The asyncio channel from every command source to the tour.

    Sources call :meth:`submit` (or :meth:`submit_nowait` from a callback,
    :meth:`submit_threadsafe` from another thread such as a Zenoh subscriber); the tour
    iterates ``async for pending in channel`` and replies to each. After :meth:`close`
    (the tour is over) every pending and later command is answered ``no_tour``.
    """

    def __init__(self) -> None:
        self._queue: asyncio.Queue[PendingCommand | None] = asyncio.Queue()
        self._closed = False
        self.loop: asyncio.AbstractEventLoop | None = None

    @property
    def closed(self) -> bool:
        return self._closed

    def submit_nowait(self, command: OperatorCommand) -> asyncio.Future[CommandResult]:
        """Queue ``command`` now (on the loop's thread); the future gets the result."""
        loop = asyncio.get_running_loop()
        self.loop = self.loop or loop
        future: asyncio.Future[CommandResult] = loop.create_future()
        if self._closed:
            future.set_result(CommandResult("no_tour", "no tour is running"))
        else:
            self._queue.put_nowait(PendingCommand(command, future))
        return future

    async def submit(self, command: OperatorCommand) -> CommandResult:
        """Queue ``command`` and wait for the tour's decision."""
        return await self.submit_nowait(command)

    def submit_threadsafe(
        self, command: OperatorCommand, loop: asyncio.AbstractEventLoop | None = None
    ) -> concurrent.futures.Future[CommandResult]:
        """Queue ``command`` from another thread (``loop``: the tour's loop)."""
        target = loop or self.loop
        if target is None:
            raise RuntimeError("OperatorChannel.submit_threadsafe: no loop; pass the tour's loop")
        return asyncio.run_coroutine_threadsafe(self.submit(command), target)

    async def get(self) -> PendingCommand | None:
        """The next command, or ``None`` once the channel is closed."""
        self.loop = self.loop or asyncio.get_running_loop()
        if self._closed and self._queue.empty():
            return None
        item = await self._queue.get()
        return item

    async def __aiter__(self) -> AsyncIterator[PendingCommand]:
        while True:
            item = await self.get()
            if item is None:
                return
            yield item

    def close(self, message: str = "the tour has ended") -> None:
        """Answer every waiting command ``no_tour`` and refuse later ones."""
        if self._closed:
            return
        self._closed = True
        while not self._queue.empty():
            item = self._queue.get_nowait()
            if item is not None:
                item.reply(CommandResult("no_tour", message))
        self._queue.put_nowait(None)  # wakes a consumer waiting in get()
