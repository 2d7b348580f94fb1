"""The console's web server: one page, a state endpoint, an event stream, commands.

A :class:`Console` holds one :class:`RobotFeed` per robot it shows (one for ``play``,
several for a fleet) and serves them with starlette on uvicorn, in a thread of its own
with its own asyncio loop: the run it watches may be on a virtual or scaled loop, and
the page must keep real time whatever that run does. Feeds are filled from the run's
thread (a trace sink) and commands go back to the run's loop
(``run_coroutine_threadsafe``), so the server never touches the run's objects directly.

Routes (docs/console.md): ``GET /`` the page, ``GET /static/…`` its JS/CSS,
``GET /api/state`` (``?t=`` in replay, ``?robot=``), ``GET /api/events`` (WebSocket:
header, then what happened since the current exhibit started, then live),
``POST /api/command`` (``Authorization: Bearer TOKEN``), ``GET /api/audio`` (replay).
Every route but the page and its static files needs the token; the page keeps it.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import hmac
import ipaddress
import json
import os
import secrets
import socket
import threading
from collections.abc import Callable, Coroutine, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from mentorguide.console.state import Room, TraceIndex, state_at
from mentorguide.errors import MentorguideError
from mentorguide.trace import TraceEvent

__all__ = [
    "COMMANDS",
    "DEFAULT_PORT",
    "TOKEN_ENV",
    "CommandHandler",
    "CommandResult",
    "Console",
    "ConsoleError",
    "RobotFeed",
    "is_loopback",
    "parse_address",
    "replay_feed",
]

COMMANDS: tuple[str, ...] = ("pause", "resume", "skip", "repeat", "goto", "stop", "preempt")
"""The operator commands the console sends (SPEC §11, plus ``preempt`` for ``play``)."""

DEFAULT_PORT = 8765
TOKEN_ENV = "MENTORGUIDE_TOKEN"


class ConsoleError(MentorguideError):
    """The console cannot start: a bad address, a port in use, a missing extra."""


@dataclass(frozen=True, slots=True)
class CommandResult:
    """What a command did: HTTP status (200 applied, 409 does not apply now) and why."""

    status: int
    message: str
    event: TraceEvent | None = None


CommandHandler = Callable[[str, str | None], Coroutine[Any, Any, CommandResult]]
"""``handler(command, exhibit)``, run on the controller's loop."""


def parse_address(text: str, *, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``8765``, ``127.0.0.1:8765``, ``[::1]:8765`` → (host, port)."""
    text = text.strip()
    host, port_text = default_host, text
    if text.startswith("["):
        host, _, rest = text[1:].partition("]")
        port_text = rest.lstrip(":")
    elif text.count(":") == 1:
        host, port_text = text.split(":")
    try:
        port = int(port_text)
    except ValueError:
        raise ConsoleError(
            f"console address {text!r}: expected [HOST:]PORT, e.g. 8765 or 127.0.0.1:8765"
        ) from None
    if not 0 <= port <= 65535:
        raise ConsoleError(f"console address {text!r}: port must be 0-65535 (got {port})")
    return host or default_host, port


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass
class _Subscriber:
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue[dict[str, Any]]


@dataclass
class RobotFeed:
    """One robot's events as the console sees them, plus how to command it.

    ``publish`` is a trace sink (any thread). ``begin`` starts a new exhibit or scenario
    (the history the stream replays restarts there). ``now`` gives the robot's present
    trace time from any thread; ``handler`` runs a command on ``loop``.
    """

    robot: str
    room: Room = field(default_factory=Room)
    now: Callable[[], float] | None = None
    handler: CommandHandler | None = None
    loop: asyncio.AbstractEventLoop | None = None
    header: dict[str, Any] = field(default_factory=dict)
    events: list[TraceEvent] = field(default_factory=list)
    title: str = ""
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    _subscribers: list[_Subscriber] = field(default_factory=list, repr=False)
    _index: TraceIndex | None = field(default=None, repr=False)
    _version: int = 0
    _index_version: int = -1
    _history_from: int = 0
    alive: bool = True

    def begin(self, header: dict[str, Any] | None = None, *, title: str = "") -> None:
        """A new scenario (or exhibit) starts: its events replace the old ones."""
        with self._lock:
            if header is not None:
                self.header = dict(header)
            self.events = []
            self._history_from = 0
            self.title = title
            self._version += 1
        self._push({"event": "begin", "title": title, "robot": self.robot})

    def publish(self, event: TraceEvent) -> None:
        """A trace sink: keep the event and pass it to every open stream."""
        if event.get("event") == "header":
            with self._lock:
                self.header = dict(event)
            return
        with self._lock:
            if event.get("event") == "exhibit_start":
                self._history_from = len(self.events)  # the stream replays from here
            self.events.append(event)
            self._version += 1
        self._push({**event, "robot": self.robot})

    def backfill(self, header: dict[str, Any] | None, events: Sequence[TraceEvent]) -> None:
        """A late console's history (``header`` and the events since the current
        exhibit started) put before the live events that overtook it: the history up to
        the first live event it holds (by time when it holds none), the header if none
        came live."""
        with self._lock:
            if header is not None and not self.header:
                self.header = dict(header)
            live = self.events
            older = list(events)
            if live:
                try:
                    older = older[: older.index(live[0])]
                except ValueError:
                    first = float(live[0].get("t", 0.0))
                    older = [e for e in older if float(e.get("t", 0.0)) < first]
            self.events = older + live
            starts = [i for i, e in enumerate(self.events) if e.get("event") == "exhibit_start"]
            self._history_from = starts[-1] if starts else 0
            self._version += 1

    def _push(self, message: dict[str, Any]) -> None:
        with self._lock:
            subscribers = list(self._subscribers)
        for sub in subscribers:
            with contextlib.suppress(RuntimeError):  # that loop is closed: it is going away
                sub.loop.call_soon_threadsafe(sub.queue.put_nowait, message)

    def subscribe(self, sub: _Subscriber) -> list[dict[str, Any]]:
        """Register a stream; returns the header and the history to send first."""
        with self._lock:
            self._subscribers.append(sub)
            history = [{**self.header, "robot": self.robot}] + [
                {**e, "robot": self.robot} for e in self.events[self._history_from :]
            ]
        return history

    def history(self) -> list[dict[str, Any]]:
        """The header and the events since the current scenario (or exhibit) started."""
        with self._lock:
            return [dict(self.header), *self.events[self._history_from :]]

    def unsubscribe(self, sub: _Subscriber) -> None:
        with self._lock, contextlib.suppress(ValueError):
            self._subscribers.remove(sub)

    def index(self) -> TraceIndex:
        with self._lock:
            if self._index is None or self._index_version != self._version:
                self._index = TraceIndex(list(self.events))
                self._index_version = self._version
            return self._index

    def present(self) -> float:
        index = self.index()
        if self.now is not None:
            return max(self.now(), index.end)
        return index.end

    def state(self, t: float | None = None) -> dict[str, Any]:
        index = self.index()
        at = self.present() if t is None else t
        out = state_at(index, at, self.room, robot=self.robot)
        out["header"] = self.header or out.get("header")
        out["title"] = self.title
        out["alive"] = self.alive
        out["commands"] = list(COMMANDS) if self.handler is not None else []
        return out


class Console:
    """The web console for some robots (live) or one trace (``mode="replay"``)."""

    def __init__(
        self,
        *,
        token: str | None = None,
        mode: str = "live",
        audio: Path | None = None,
        title: str = "mentorguide console",
    ) -> None:
        self.token = token or os.environ.get(TOKEN_ENV) or secrets.token_urlsafe(24)
        self.token_given = bool(token or os.environ.get(TOKEN_ENV))
        self.mode = mode
        self.audio = audio
        self.title = title
        self.feeds: dict[str, RobotFeed] = {}
        self._server: Any = None
        self._thread: threading.Thread | None = None
        self.host = "127.0.0.1"
        self.port = 0
        self._inflight = 0
        self._inflight_lock = threading.Lock()

    # ------------------------------------------------------------------ feeds

    def add_feed(self, feed: RobotFeed) -> RobotFeed:
        self.feeds[feed.robot] = feed
        return feed

    def feed(self, robot: str | None) -> RobotFeed | None:
        if robot:
            return self.feeds.get(robot)
        return next(iter(self.feeds.values()), None)

    # ------------------------------------------------------------------ auth

    def _token_ok(self, given: str | None) -> bool:
        return bool(given) and hmac.compare_digest(str(given), self.token)

    def _bearer(self, headers: Any) -> str | None:
        value = headers.get("authorization", "")
        scheme, _, credential = value.partition(" ")
        return credential.strip() if scheme.lower() == "bearer" else None

    def _request_token(self, request: Any) -> str | None:
        return self._bearer(request.headers) or request.query_params.get("token")

    # ------------------------------------------------------------------ app

    def app(self) -> Any:
        """The starlette application (tests may drive it with starlette's TestClient)."""
        try:
            from starlette.applications import Starlette
            from starlette.background import BackgroundTask
            from starlette.responses import FileResponse, JSONResponse, Response
            from starlette.routing import Route, WebSocketRoute
            from starlette.websockets import WebSocket, WebSocketDisconnect
        except ImportError as exc:
            raise ConsoleError(
                "the console needs starlette and uvicorn; install them with: "
                "pip install 'mentorguide[console]'"
            ) from exc

        static = resources.files("mentorguide.console") / "static"

        def unauthorized() -> Response:
            return JSONResponse(
                {"error": "unauthorized: give the console's token (Authorization: Bearer TOKEN)"},
                status_code=401,
                headers={"WWW-Authenticate": "Bearer"},
            )

        async def page(request: Any) -> Response:
            body = (static / "index.html").read_text(encoding="utf-8")
            return Response(
                body,
                media_type="text/html",
                headers={"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"},
            )

        async def static_file(request: Any) -> Response:
            name = request.path_params["name"]
            if name not in ("console.js", "console.css"):
                return Response("not found", status_code=404)
            kind = "text/javascript" if name.endswith(".js") else "text/css"
            return Response((static / name).read_text(encoding="utf-8"), media_type=kind)

        async def info(request: Any) -> Response:
            if not self._token_ok(self._request_token(request)):
                return unauthorized()
            return JSONResponse(self.info())

        async def state(request: Any) -> Response:
            if not self._token_ok(self._request_token(request)):
                return unauthorized()
            t_text = request.query_params.get("t")
            try:
                t = float(t_text) if t_text is not None else None
            except ValueError:
                return JSONResponse({"error": f"t: expected seconds (got {t_text!r})"}, 400)
            robot = request.query_params.get("robot")
            if robot:
                feed = self.feeds.get(robot)
                if feed is None:
                    return JSONResponse({"error": f"no robot {robot!r}"}, status_code=404)
                return JSONResponse({"mode": self.mode, "robots": {robot: feed.state(t)}})
            return JSONResponse(
                {
                    "mode": self.mode,
                    "robots": {r: f.state(t) for r, f in list(self.feeds.items())},
                }
            )

        async def command(request: Any) -> Response:
            if not self._token_ok(self._bearer(request.headers)):
                return unauthorized()
            try:
                body = await request.json()
            except (json.JSONDecodeError, UnicodeDecodeError):
                return JSONResponse({"error": "the body must be JSON"}, status_code=400)
            if not isinstance(body, dict):
                return JSONResponse({"error": "the body must be a JSON object"}, 400)
            name = body.get("command")
            if name not in COMMANDS:
                return JSONResponse(
                    {"error": f"command: expected one of {', '.join(COMMANDS)} (got {name!r})"},
                    status_code=400,
                )
            feed = self.feed(body.get("robot"))
            if feed is None:
                return JSONResponse(
                    {"error": f"robot: no robot {body.get('robot')!r}; known: {list(self.feeds)}"},
                    status_code=404,
                )
            if feed.handler is None or feed.loop is None:
                return JSONResponse(
                    {"error": f"robot {feed.robot!r} takes no commands here ({self.mode})"},
                    status_code=409,
                )
            exhibit = body.get("exhibit")
            with self._inflight_lock:
                self._inflight += 1

            def answered() -> None:
                with self._inflight_lock:
                    self._inflight -= 1

            try:
                response = await _apply(feed, name, exhibit)
            except BaseException:
                answered()
                raise
            response.background = BackgroundTask(answered)  # runs once the answer is sent
            return response

        async def _apply(feed: RobotFeed, name: str, exhibit: Any) -> Response:
            assert feed.handler is not None and feed.loop is not None
            future: concurrent.futures.Future[CommandResult] = asyncio.run_coroutine_threadsafe(
                feed.handler(name, str(exhibit) if exhibit else None), feed.loop
            )
            try:
                result = await asyncio.wait_for(asyncio.wrap_future(future), 15.0)
            except TimeoutError:
                return JSONResponse({"error": "the robot did not answer within 15 s"}, 504)
            except Exception as exc:  # the handler's bug must not kill the console
                return JSONResponse({"error": f"{type(exc).__name__}: {exc}"}, 500)
            payload: dict[str, Any] = {"robot": feed.robot, "command": name}
            payload["ok" if result.status == 200 else "error"] = result.message
            if result.event is not None:
                payload["event"] = result.event
            return JSONResponse(payload, status_code=result.status)

        async def audio(request: Any) -> Response:
            if not self._token_ok(self._request_token(request)):
                return unauthorized()
            if self.audio is None:
                return Response("no audio", status_code=404)
            return FileResponse(self.audio, media_type="audio/wav")

        async def events(ws: WebSocket) -> None:
            if not self._token_ok(ws.query_params.get("token")):
                await ws.close(code=1008)  # before accept: the handshake is refused
                return
            await ws.accept()
            loop = asyncio.get_running_loop()
            sub = _Subscriber(loop, asyncio.Queue())
            wanted = ws.query_params.get("robot")
            feeds = [f for r, f in list(self.feeds.items()) if not wanted or r == wanted]
            try:
                for f in feeds:
                    for message in f.subscribe(sub):
                        await ws.send_text(json.dumps(message, ensure_ascii=False))
                while True:
                    message = await sub.queue.get()
                    await ws.send_text(json.dumps(message, ensure_ascii=False))
            except (WebSocketDisconnect, RuntimeError, OSError):
                pass
            finally:
                for f in feeds:
                    f.unsubscribe(sub)

        return Starlette(
            routes=[
                Route("/", page),
                Route("/static/{name}", static_file),
                Route("/api/info", info),
                Route("/api/state", state),
                Route("/api/command", command, methods=["POST"]),
                Route("/api/audio", audio),
                WebSocketRoute("/api/events", events),
            ]
        )

    def info(self) -> dict[str, Any]:
        from mentorguide.experiment.timeline_html import SOURCE_COLOURS

        first = self.feed(None)
        speech_start = 0.0
        if first is not None:
            speech_start = next(
                (float(e["t"]) for e in first.events if e.get("event") == "speech_start"), 0.0
            )
        return {
            "colours": SOURCE_COLOURS,
            "speech_start": speech_start,
            "mode": self.mode,
            "title": self.title,
            "robots": list(self.feeds),
            "audio": self.audio is not None,
            "commands": list(COMMANDS),
        }

    # ------------------------------------------------------------------ serving

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def url_with_token(self, *, redact: bool | None = None) -> str:
        """The URL to open; the token is shown only when the console made it up."""
        hide = self.token_given if redact is None else redact
        return self.url + ("?token=…" if hide else f"?token={self.token}")

    def start(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        *,
        allow_remote: bool = False,
        warn: Callable[[str], None] | None = None,
    ) -> str:
        """Serve in a background thread; returns the URL (without the token)."""
        try:
            import uvicorn
        except ImportError as exc:
            raise ConsoleError(
                "the console needs starlette and uvicorn; install them with: "
                "pip install 'mentorguide[console]'"
            ) from exc
        if not is_loopback(host):
            if not allow_remote:
                raise ConsoleError(
                    f"console address {host}: not a loopback address; the console listens on "
                    "127.0.0.1 unless you pass --allow-remote (then anyone who can reach it "
                    "and has the token can command the robot)"
                )
            if warn is not None:
                warn(
                    f"warning: the console listens on {host}, beyond this machine; commands "
                    "need the token, but HTTP is not encrypted: put it behind TLS or a tunnel"
                )
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise ConsoleError(
                f"console address {host}:{port}: cannot listen there ({exc.strerror}); "
                "pick another port with --console PORT"
            ) from exc
        sock.listen(64)
        sock.set_inheritable(True)
        self.host, self.port = host, sock.getsockname()[1]
        config = uvicorn.Config(
            self.app(),
            log_level="warning",
            access_log=False,  # request lines carry ?token=: never log them
            lifespan="off",
            ws="websockets-sansio" if _has_sansio() else "auto",
        )
        self._server = uvicorn.Server(config)
        started = threading.Event()

        def serve() -> None:
            started.set()
            self._server.run(sockets=[sock])

        self._thread = threading.Thread(target=serve, name="mentorguide-console", daemon=True)
        self._thread.start()
        started.wait(5.0)
        for _ in range(200):
            if getattr(self._server, "started", False):
                break
            threading.Event().wait(0.02)
        return self.url

    def stop(self) -> None:
        """Stop serving (a command being answered gets its answer first, within 2 s)."""
        for _ in range(100):
            with self._inflight_lock:
                if self._inflight == 0:
                    break
            threading.Event().wait(0.02)
        if self._server is not None:
            self._server.should_exit = True
            for feed in self.feeds.values():
                feed._push({"event": "console_closed"})
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def __enter__(self) -> Console:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _has_sansio() -> bool:
    try:
        import websockets.asyncio  # noqa: F401
        from uvicorn.protocols.websockets import websockets_sansio_impl  # noqa: F401
    except ImportError:
        return False
    return True


def replay_feed(
    events: Sequence[TraceEvent], room: Room, *, robot: str = "replay", title: str = ""
) -> RobotFeed:
    """A feed holding a whole trace (replay: the page asks for the state at each t)."""
    feed = RobotFeed(robot=robot, room=room, title=title)
    header = next((e for e in events if e.get("event") == "header"), None)
    feed.header = dict(header) if header else {"event": "header", "schema": 2, "robot": robot}
    feed.events = [e for e in events if e.get("event") != "header"]
    feed._version += 1
    return feed
