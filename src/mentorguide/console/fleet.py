"""A fleet over Zenoh: robots announce themselves, controllers take commands, one console.

Every key is under ``mentorguide/<robot_id>/`` (:class:`~mentorguide.backends.conversions.zenoh.ZenohKeys`):

- ``alive`` — the robot's liveliness token (``sim-robot`` declares it); the console
  lists the robots whose token it sees, and marks one lost when the token goes;
- ``trace`` — the controller's trace events, live (``publish_trace``), a ``header``
  event at the start of each scenario;
- ``operator`` — the operator key every controller listens on (``tour`` and ``play``,
  :func:`mentorguide.guide.keys.subscribe_operator`): a JSON command put there is
  answered on ``operator/result`` (``{"command", "result", "ok", "message"}``); the
  console relays its commands this way, with ``"source": "console"``;
- ``history`` — a queryable of the controller: the header and the events since the
  current scenario started, for a console that joins late.

:func:`serve_history` is the controller's side, :class:`FleetWatcher` the console's.
Nothing here routes: the Zenoh router (``mentorguide router``) does.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import Callable
from typing import Any

from mentorguide.console.server import CommandHandler, CommandResult, Console, RobotFeed
from mentorguide.console.state import Room

__all__ = ["FleetWatcher", "history_key", "operator_key", "serve_history", "trace_history"]

_PREFIX = "mentorguide"


def operator_key(robot: str) -> str:
    return f"{_PREFIX}/{robot}/operator"


def history_key(robot: str) -> str:
    return f"{_PREFIX}/{robot}/history"


def serve_history(actuator: Any, history: Callable[[], list[dict[str, Any]]]) -> Callable[[], None]:
    """Answer ``history`` queries for the actuator's robot (a console that joins late)."""
    session = actuator.session
    key = history_key(actuator.keys.robot)

    def on_query(query: Any) -> None:
        with contextlib.suppress(Exception):
            query.reply(key, json.dumps({"events": history()}, ensure_ascii=False).encode())
        with contextlib.suppress(Exception):
            query.drop()

    queryable = session.declare_queryable(key, on_query)

    def close() -> None:
        with contextlib.suppress(Exception):
            queryable.undeclare()

    return close


def trace_history(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """What a ``history`` query answers for a tour's trace: its header and the events
    since the current exhibit started (all of them before the first exhibit), as a
    play's :meth:`~mentorguide.console.server.RobotFeed.history` does for its scenario."""
    events = list(events)  # (a snapshot: the run appends on its own thread)
    head = [e for e in events[:1] if e.get("event") == "header"]
    body = events[len(head) :]
    start = next(
        (i for i in range(len(body) - 1, -1, -1) if body[i].get("event") == "exhibit_start"), 0
    )
    return [*head, *body[start:]]


class FleetWatcher:
    """The console's side: robots from liveliness tokens, their traces, their commands."""

    def __init__(self, console: Console, endpoint: str, room: Room) -> None:
        self.console = console
        self.endpoint = endpoint
        self.room = room
        self.session: Any = None
        self._decls: list[Any] = []
        self._loop: asyncio.AbstractEventLoop | None = None
        self._last_seen: dict[str, tuple[float, float]] = {}
        self._done: set[str] = set()
        self._waiting: dict[str, list[asyncio.Future[dict[str, Any]]]] = {}

    async def open(self) -> FleetWatcher:
        from mentorguide.backends.zenoh import _open_client

        self._loop = asyncio.get_running_loop()
        self.session = await _open_client(self.endpoint)
        live = self.session.liveliness()
        self._decls.append(
            live.declare_subscriber(f"{_PREFIX}/*/alive", self._on_alive, history=True)
        )
        self._decls.append(self.session.declare_subscriber(f"{_PREFIX}/*/trace", self._on_trace))
        self._decls.append(
            self.session.declare_subscriber(f"{_PREFIX}/*/operator/result", self._on_result)
        )
        return self

    def _on_result(self, sample: Any) -> None:
        robot = self._robot_of(sample.key_expr)
        try:
            answer = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        waiting = self._waiting.get(robot)
        if waiting and self._loop is not None:
            future = waiting.pop(0)
            self._loop.call_soon_threadsafe(_settle, future, answer)

    def _robot_of(self, key: Any) -> str:
        parts = str(key).split("/")
        return parts[1] if len(parts) > 2 else str(key)

    def _feed(self, robot: str) -> RobotFeed:
        feed = self.console.feeds.get(robot)
        if feed is None:
            feed = RobotFeed(
                robot=robot,
                room=self.room,
                now=lambda: self._now(robot),
                handler=self._handler(robot),
                loop=self._loop,
            )
            self.console.add_feed(feed)
            assert self._loop is not None
            with contextlib.suppress(RuntimeError):
                asyncio.run_coroutine_threadsafe(self._fetch_history(feed), self._loop)
        return feed

    def _now(self, robot: str) -> float:
        """The robot's trace time: its last event's, moved on by the wall clock since."""
        t, at = self._last_seen.get(robot, (0.0, time.monotonic()))
        if robot in self._done:
            return t
        return t + (time.monotonic() - at)

    def _on_alive(self, sample: Any) -> None:
        import zenoh

        robot = self._robot_of(sample.key_expr)
        feed = self._feed(robot)
        feed.alive = sample.kind != zenoh.SampleKind.DELETE

    def _on_trace(self, sample: Any) -> None:
        robot = self._robot_of(sample.key_expr)
        try:
            event = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        if not isinstance(event, dict):
            return
        event.pop("v", None)
        feed = self._feed(robot)
        if event.get("event") == "header":
            feed.begin(event, title=str(event.get("title", "")))
            self._last_seen[robot] = (0.0, time.monotonic())
            self._done.discard(robot)
            return
        if "t" in event:
            self._last_seen[robot] = (float(event["t"]), time.monotonic())
        if event.get("event") in ("done", "tour_done"):
            self._done.add(robot)
        feed.publish(event)

    async def _fetch_history(self, feed: RobotFeed) -> None:
        from mentorguide.backends.zenoh import _get_one

        raw = await asyncio.to_thread(_get_one, self.session, history_key(feed.robot), None, 2.0)
        if not raw:
            return
        with contextlib.suppress(ValueError, TypeError, KeyError, AttributeError):
            events = [e for e in json.loads(raw)["events"] if isinstance(e, dict)]
            header = next((e for e in events if e.get("event") == "header"), None)
            body = [e for e in events if e.get("event") != "header"]
            if not feed.events and header is not None:
                feed.begin(header, title=str(header.get("title", "")))
            # live events that arrived first stay; the history goes before them
            feed.backfill(header, body)

    def _handler(self, robot: str) -> CommandHandler:
        async def handle(command: str, exhibit: str | None) -> CommandResult:
            assert self._loop is not None
            body: dict[str, Any] = {"command": command, "source": "console"}
            if exhibit:
                body["exhibit"] = exhibit
            future: asyncio.Future[dict[str, Any]] = self._loop.create_future()
            self._waiting.setdefault(robot, []).append(future)
            await asyncio.to_thread(
                self.session.put, operator_key(robot), json.dumps(body).encode()
            )
            try:
                answer = await asyncio.wait_for(future, 12.0)
            except TimeoutError:
                with contextlib.suppress(ValueError):
                    self._waiting.get(robot, []).remove(future)
                return CommandResult(
                    409, f"{command}: no controller of robot {robot!r} answered on Zenoh"
                )
            code = str(answer.get("result", "?"))
            message = f"{code}: {answer.get('message') or code}"
            return CommandResult(200 if answer.get("ok") else 409, message)

        return handle

    async def aclose(self) -> None:
        def close() -> None:
            for d in self._decls:
                with contextlib.suppress(Exception):
                    d.undeclare()
            if self.session is not None:
                with contextlib.suppress(Exception):
                    self.session.close()

        await asyncio.to_thread(close)


def _settle(future: asyncio.Future[dict[str, Any]], answer: dict[str, Any]) -> None:
    if not future.done():
        future.set_result(answer)
