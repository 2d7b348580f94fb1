"""Live to Foxglove: a trace sink that streams the MCAP layout over Foxglove's WebSocket.

``play``, ``demo`` and ``tour`` start one :class:`FoxgloveLive` with ``--foxglove
[PORT]`` and attach every trace they write to it; the Foxglove app connects to
``ws://127.0.0.1:PORT`` (the ``foxglove.websocket.v1`` protocol, served by the
``foxglove-sdk`` package) and shows the same channels as an exported MCAP file, as they
happen. The server listens on loopback only. Log times are wall-clock nanoseconds: the
moment the trace's first event arrived plus its trace time.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

from mentorguide.export import require
from mentorguide.export.channels import (
    FIXED_TOPICS,
    SCHEMAS,
    ChannelMapper,
    ChannelMessage,
    agent_topic,
    schema_of,
    to_ns,
)
from mentorguide.export.model import RecordingBuilder, Room, event_time
from mentorguide.trace import Trace, TraceEvent

__all__ = ["DEFAULT_PORT", "LINGER", "FoxgloveLive"]

DEFAULT_PORT = 8765
"""Foxglove's usual WebSocket port."""
LINGER = 0.5
"""Seconds the server stays up after the run, to deliver what is still queued."""


class FoxgloveLive:
    """A Foxglove WebSocket server on loopback fed by traces (:meth:`attach`).

    Channels for the fixed topics and for every agent in ``agents`` are advertised at
    :meth:`start`, so a client that connects before the run sees them all; an agent not
    named gets its channel when it first acts. ``port=0`` picks a free port.
    """

    def __init__(
        self,
        *,
        port: int = DEFAULT_PORT,
        room: Room | None = None,
        agents: tuple[str, ...] = (),
        name: str = "mentorguide",
    ) -> None:
        self.room = room if room is not None else Room()
        self._requested_port = port
        self._agents = agents
        self._name = name
        self._server: Any = None
        self._context: Any = None
        self._channels: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._resend = False
        self._builder: RecordingBuilder | None = None
        self._mapper: ChannelMapper | None = None
        self.sent = 0
        """Messages logged so far (every channel)."""

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> FoxgloveLive:
        foxglove = require("foxglove", "--foxglove (live streaming to Foxglove)")
        from foxglove.websocket import ServerListener

        from mentorguide.errors import ExportError

        self._context = foxglove.Context()
        live = self

        class _Listener(ServerListener):
            def on_subscribe(self, client: Any, channel: Any) -> None:
                if channel.topic == "/mentorguide/scene":
                    live._resend = True  # a late client gets the room on the next event

        try:
            self._server = foxglove.start_server(
                name=self._name,
                host="127.0.0.1",
                port=self._requested_port,
                context=self._context,
                server_listener=_Listener(),
                message_backlog_size=65536,
            )
        except Exception as exc:  # the SDK raises its own error types for a busy port
            raise ExportError(
                f"--foxglove: cannot listen on 127.0.0.1:{self._requested_port}: {exc}; "
                "give another port (--foxglove PORT) or stop what uses it"
            ) from exc
        for topic in (*FIXED_TOPICS, *(agent_topic(a) for a in self._agents)):
            self._channel(topic)
        return self

    @property
    def port(self) -> int:
        if self._server is None:
            return self._requested_port
        return int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def close(self, linger: float = LINGER) -> None:
        """Stop the server after ``linger`` seconds (so clients get the last messages:
        the SDK sends from its own threads); safe to call twice."""
        server, self._server = self._server, None
        if server is not None:
            if self.sent and linger > 0:
                time.sleep(linger)  # shutdown only, in wall time: no control timing here
            server.stop()
        for channel in self._channels.values():
            channel.close()
        self._channels.clear()

    def __enter__(self) -> FoxgloveLive:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ streaming

    def attach(self, trace: Trace, room: Room | None = None) -> None:
        """Stream ``trace`` from now on (a new scenario: a new recording state)."""
        with self._lock:
            self._builder = RecordingBuilder(room if room is not None else self.room)
            self._mapper = None
        trace.add_sink(self.on_event)

    def on_event(self, event: TraceEvent) -> None:
        """The trace sink: log what ``event`` means on every channel it touches."""
        with self._lock:
            builder = self._builder
            if builder is None:
                builder = self._builder = RecordingBuilder(self.room)
            if self._mapper is None:  # wall-clock base at the first event
                self._mapper = ChannelMapper(
                    builder.room, time.time_ns() - to_ns(event_time(event))
                )
            mapper = self._mapper
            resend = self._resend and mapper.opened  # else the scene goes out now anyway
            self._resend = False
            changes = builder.feed(event)
            messages = mapper.messages(event, changes, pose=builder.pose)
            if resend:
                messages = mapper.opening(event_time(event), builder.pose) + messages
            for message in messages:
                self._log(message)

    def _log(self, message: ChannelMessage) -> None:
        if self._server is None:
            return
        self._channel(message.topic).log(message.data(), log_time=message.log_time)
        self.sent += 1

    def _channel(self, topic: str) -> Any:
        channel = self._channels.get(topic)
        if channel is None:
            import foxglove

            name = schema_of(topic)
            schema = foxglove.Schema(
                name=name, encoding="jsonschema", data=json.dumps(SCHEMAS[name]).encode()
            )
            channel = foxglove.Channel(
                topic, schema=schema, message_encoding="json", context=self._context
            )
            self._channels[topic] = channel
        return channel
