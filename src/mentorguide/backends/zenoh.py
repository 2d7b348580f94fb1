"""The Zenoh backend, controller side: a robot in another process as an Actuator.

:class:`ZenohRobot` sends each :class:`~mentorguide.protocols.Command` as a query on
``mentorguide/<robot>/act/<agent>`` and reads the robot's progress as a stream of
replies (``ConsolidationMode.NONE``: otherwise zenoh collapses them into the last one).
Cancelling ``perform`` puts a message on the ``cancel`` key — a zenoh cancellation
token would only end the local reply stream, the robot would carry on — and waits a
bounded time for the robot to confirm. :class:`ZenohSpeech` is the robot's speech
service seen as a :class:`~mentorguide.protocols.SpeechEngine` (marks reported by the
robot), and :meth:`ZenohRobot.publish_trace` puts every trace event on the ``trace``
key so another process can watch (:func:`watch_trace`).

Zenoh calls back on its own threads; every callback is handed to the event loop with
``call_soon_threadsafe`` (:class:`~mentorguide.backends._bridge.LoopBridge`). The
session is always closed in :meth:`ZenohRobot.aclose` (an open session keeps the
process from exiting). The controller opens a *client* session that connects to the
robot's endpoint and listens nowhere; multicast and gossip scouting are off. An
endpoint with nothing behind it, or with a zenoh node but no robot, raises
:class:`~mentorguide.errors.BackendUnavailable` naming the endpoint and what to start.
If the robot process dies, its liveliness token disappears and every pending
``perform`` fails with :class:`~mentorguide.errors.ActuatorFailed` at once; the robot
is then *lost*: :class:`ZenohRobot` is a :class:`~mentorguide.protocols.RobotLiveness`
(:meth:`ZenohRobot.wait_lost` returns a :class:`~mentorguide.errors.RobotLost`, which
the player turns into ``done`` reason ``robot_lost``; :meth:`ZenohRobot.wait_alive`
waits for it to come back).

One controller at a time (SPEC §12): after declaring its liveliness token a controller
*claims* the robot (``claim`` key); the robot refuses every other controller, naming
the owner (:class:`~mentorguide.errors.RobotBusy`), until the owner's token ends.
Endpoints must be loopback unless ``allow_remote`` (the CLI's ``--allow-remote``), and
``config_file`` (``--zenoh-config``) loads a Zenoh JSON5 configuration (TLS, access
control) under mentorguide's mode, endpoints and scouting.

This module runs on a real-time loop (``RealClock``): a remote robot moves in real time.
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import json
import math
import os
import re
import socket
import uuid
from collections.abc import AsyncGenerator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mentorguide.backends._bridge import LoopBridge
from mentorguide.backends.conversions.zenoh import (
    ZenohKeys,
    from_act_status,
    from_claim_reply,
    from_speech_event,
    from_speech_plan,
    from_trace_event,
    navigate_command,
    robot_id,
    to_cancel,
    to_claim,
    to_command,
    to_speech_request,
    to_trace_event,
    to_utterance,
)
from mentorguide.backends.sim import expected_navigation_seconds
from mentorguide.errors import (
    ActuatorFailed,
    BackendError,
    BackendUnavailable,
    NavigationFailed,
    RobotBusy,
    RobotLost,
    SpeechError,
)
from mentorguide.protocols import (
    Clock,
    Command,
    ProgressCallback,
    SpeechEvent,
    SpeechListener,
    Utterance,
)
from mentorguide.trace import Trace, TraceEvent

if TYPE_CHECKING:
    import zenoh as _zenoh

    from mentorguide.player.speech.plan import SpeechPlan
    from mentorguide.profile import Profile

__all__ = [
    "DEFAULT_ENDPOINT",
    "INSTALL_HINT",
    "ZenohRobot",
    "ZenohSpeech",
    "close_session",
    "import_zenoh",
    "is_loopback",
    "open_actuator",
    "open_client",
    "remote_warning",
    "watch_trace",
    "zenoh_config",
    "zenoh_error_text",
]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where the robot listens by default: loopback only."""

INSTALL_HINT = "pip install 'mentorguide[zenoh]'"

_ROBOT_HINT = "start the robot first: mentorguide sim-robot --zenoh {endpoint}"

_LOST_GRACE = 0.5
"""Seconds a broken reply stream waits for the robot's liveliness to say it is gone
(the token's end and the stream's end travel separately)."""


def import_zenoh() -> Any:
    """The ``zenoh`` module, or :class:`BackendUnavailable` with the install line."""
    try:
        import zenoh
    except ImportError as exc:
        raise BackendUnavailable(
            f"backend 'zenoh': the Python package eclipse-zenoh is not installed; "
            f"install it with: {INSTALL_HINT}"
        ) from exc
    return zenoh


_LOCAL_PROTOCOLS = frozenset({"unixsock-stream", "unixpipe"})
"""Endpoint protocols that never leave the machine."""


def is_loopback(endpoint: str) -> bool:
    """Whether a zenoh endpoint (``tcp/127.0.0.1:7447``) stays on this machine.

    Loopback addresses (127.0.0.0/8, ::1), ``localhost`` and unix sockets do; any other
    address, a wildcard (``0.0.0.0``, ``[::]``) and any host name do not.
    """
    proto, _, rest = endpoint.partition("/")
    if proto in _LOCAL_PROTOCOLS:
        return True
    address = rest.split("#", 1)[0].split("?", 1)[0]
    host = address.rpartition(":")[0] if ":" in address else address
    host = host.strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _check_endpoints(endpoints: Sequence[str], allow_remote: bool) -> None:
    for endpoint in endpoints:
        if not allow_remote and not is_loopback(endpoint):
            raise BackendUnavailable(
                f"zenoh endpoint {endpoint}: not a loopback address, and robot commands "
                "over Zenoh are not authenticated (SPEC §12); to use it anyway pass "
                "--allow-remote (allow_remote=True), with --zenoh-config FILE setting TLS "
                "and access control; or use tcp/127.0.0.1:PORT"
            )


def remote_warning(endpoints: Sequence[str], config_file: str | Path | None = None) -> str | None:
    """The warning to print before opening non-loopback ``endpoints`` (None: all local).

    Commands are unauthenticated unless the configuration file sets TLS (``tls/`` or
    ``quic/`` endpoints) and enables access control; with both, there is no warning.
    """
    remote = [e for e in endpoints if not is_loopback(e)]
    if not remote:
        return None
    if config_file is not None and _secured(remote, config_file):
        return None
    return (
        f"warning: {', '.join(remote)} is not loopback: anyone who can reach it can send "
        "the robot commands, which are not authenticated unless the Zenoh configuration "
        "given with --zenoh-config FILE sets TLS (tls/ endpoints) and access control"
    )


def _secured(endpoints: Sequence[str], config_file: str | Path) -> bool:
    try:
        cfg = _load_config_file(config_file)
        acl = json.loads(cfg.get_json("access_control/enabled"))
    except Exception:  # unreadable or odd: not known to be secured
        return False
    return acl is True and all(e.split("/", 1)[0] in ("tls", "quic") for e in endpoints)


def _load_config_file(config_file: str | Path) -> Any:
    zenoh = import_zenoh()
    path = Path(config_file)
    if not path.is_file():
        raise BackendUnavailable(
            f"--zenoh-config {path}: no such file; give a Zenoh JSON5 configuration file"
        )
    try:
        return zenoh.Config.from_file(str(path))
    except Exception as exc:  # zenoh.ZError: not JSON5, or unknown keys
        raise BackendUnavailable(
            f"--zenoh-config {path}: not a valid Zenoh configuration "
            f"({_config_error_text(exc)}); see the zenoh DEFAULT_CONFIG.json5 for the keys"
        ) from exc


def _config_error_text(exc: BaseException) -> str:
    """zenoh's parse error without the quoted source lines (they may hold key material)."""
    lines = zenoh_error_text(exc).splitlines()
    kept = [
        line.strip()
        for line in lines
        if not re.match(r"\s*(\d+\s*)?\|", line) and line.strip() not in ("", "|")
    ]
    text = " ".join(kept)
    return text[:300] + ("…" if len(text) > 300 else "")


def zenoh_config(
    *,
    mode: str,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    config_file: str | Path | None = None,
    allow_remote: bool = False,
) -> _zenoh.Config:
    """A zenoh config: ``mode`` peer/client, explicit endpoints, no scouting at all.

    A peer with no ``listen`` endpoints would listen on every interface; callers pass
    loopback endpoints (the robot) or use client mode (the controller). A non-loopback
    endpoint raises :class:`BackendUnavailable` unless ``allow_remote``. ``config_file``
    (a Zenoh JSON5 file: TLS, access control, …) is the base; mode, endpoints and
    scouting are set over it.
    """
    zenoh = import_zenoh()
    _check_endpoints([*listen, *connect], allow_remote)
    cfg: _zenoh.Config = (
        _load_config_file(config_file) if config_file is not None else zenoh.Config()
    )
    settings: dict[str, Any] = {
        "mode": mode,
        "scouting/multicast/enabled": False,
        "scouting/gossip/enabled": False,
        "listen/endpoints": list(listen),
        "connect/endpoints": list(connect),
    }
    for key, value in settings.items():
        try:
            cfg.insert_json5(key, json.dumps(value))
        except Exception as exc:  # zenoh.ZError
            raise BackendUnavailable(
                f"zenoh config: endpoints must look like tcp/127.0.0.1:7447 "
                f"(got listen={list(listen)}, connect={list(connect)}): {zenoh_error_text(exc)}"
            ) from exc
    return cfg


def zenoh_error_text(exc: BaseException) -> str:
    """A zenoh error without its Rust source location."""
    return re.sub(r"\s+at /\S+\.rs:\d+\.?", "", str(exc)).strip()


async def open_client(
    endpoint: str, *, config_file: str | Path | None = None, allow_remote: bool = False
) -> _zenoh.Session:
    """A client session connected to ``endpoint`` (listening nowhere, no scouting), or
    :class:`BackendUnavailable` naming the endpoint; the caller closes it. A non-loopback
    endpoint needs ``allow_remote``; ``config_file`` is a Zenoh JSON5 configuration."""
    return await _open_client(endpoint, config_file=config_file, allow_remote=allow_remote)


async def _open_client(
    endpoint: str, *, config_file: str | Path | None = None, allow_remote: bool = False
) -> _zenoh.Session:
    zenoh = import_zenoh()
    config = zenoh_config(
        mode="client", connect=[endpoint], config_file=config_file, allow_remote=allow_remote
    )
    try:
        session: _zenoh.Session = await asyncio.to_thread(zenoh.open, config)
    except Exception as exc:  # zenoh.ZError: nothing listens there
        raise BackendUnavailable(
            f"zenoh endpoint {endpoint}: nothing answers there ({zenoh_error_text(exc)}); "
            + _ROBOT_HINT.format(endpoint=endpoint)
        ) from exc
    return session


class ZenohRobot:
    """A robot served over Zenoh (``mentorguide sim-robot --zenoh``), as an Actuator.

    Build it with :meth:`connect`. ``cancel_timeout`` bounds the wait for the robot to
    confirm a cancel; ``reply_slack`` is added to each query's zenoh timeout beyond the
    command's own deadline (so the forest's deadline fires first).

    It is a :class:`~mentorguide.protocols.RobotLiveness`: :attr:`alive`,
    :meth:`wait_lost` (returns the :class:`RobotLost` to raise) and :meth:`wait_alive`.
    """

    def __init__(
        self,
        session: _zenoh.Session,
        keys: ZenohKeys,
        endpoint: str,
        *,
        cancel_timeout: float = 1.0,
        reply_slack: float = 10.0,
        timeout_factor: float = 2.0,
        timeout_margin: float = 1.0,
    ) -> None:
        self.session = session
        self.keys = keys
        self.endpoint = endpoint
        self.cancel_timeout = cancel_timeout
        self.reply_slack = reply_slack
        self.timeout_factor = timeout_factor
        self.timeout_margin = timeout_margin
        self._bridge = LoopBridge()
        self._pending: dict[str, asyncio.Queue[tuple[str, bytes | None]]] = {}
        self._alive = True
        self._closed = False
        self._live_sub: Any = None
        self._token: Any = None
        self.controller_id = str(session.zid())
        self.controller_name = ""
        self._claimed = False
        self._trace_sinks: list[tuple[Trace, Any]] = []
        self._nav_count = 0
        self.base_pose: tuple[float, float, float] | None = None
        """The base's pose as the robot last reported it (read back after every move
        that did not reach its goal), for the tour's bearings."""
        self._lost = asyncio.Event()
        self._back = asyncio.Event()
        self._back.set()

    # ------------------------------------------------------------------ opening

    @classmethod
    async def connect(
        cls,
        endpoint: str = DEFAULT_ENDPOINT,
        *,
        robot: str = "mentor_1",
        timeout: float = 3.0,
        claim: bool = True,
        name: str | None = None,
        config_file: str | Path | None = None,
        allow_remote: bool = False,
        **options: Any,
    ) -> ZenohRobot:
        """Connect to the robot at ``endpoint``; ``BackendUnavailable`` if it is not there.

        With ``claim`` (the default) the robot is claimed for this controller (``name``
        says who it is in a refusal another controller gets); another controller's claim
        raises :class:`RobotBusy` naming it.
        """
        session = await _open_client(endpoint, config_file=config_file, allow_remote=allow_remote)
        keys = ZenohKeys(robot)
        try:
            present = await asyncio.to_thread(_liveliness_present, session, keys.alive, timeout)
            if not present:
                raise BackendUnavailable(
                    f"zenoh endpoint {endpoint}: a zenoh node answers but no robot "
                    f"{robot!r} is alive there (no liveliness token {keys.alive} within "
                    f"{timeout:g} s); "
                    + _ROBOT_HINT.format(endpoint=endpoint)
                    + (f" --robot {robot}" if robot != "mentor_1" else "")
                )
            self = cls(session, keys, endpoint, **options)
            self.controller_name = name or f"pid {os.getpid()} on {socket.gethostname()}"
            self._watch_liveliness()
            self._token = session.liveliness().declare_token(keys.controller(self.controller_id))
            if claim:
                await self.claim(timeout)
        except BaseException:
            await asyncio.to_thread(session.close)
            raise
        return self

    async def claim(self, timeout: float = 3.0) -> None:
        """Claim the robot for this controller (SPEC §12); :class:`RobotBusy` if another
        controller owns it. The claim lasts as long as this session's liveliness."""
        k = self.keys
        data = await asyncio.to_thread(
            _get_one,
            self.session,
            k.claim,
            to_claim(self.controller_id, self.controller_name),
            timeout,
        )
        if data is None:
            raise BackendUnavailable(
                f"zenoh robot {k.robot!r} at {self.endpoint}: no answer to the claim on "
                f"{k.claim} within {timeout:g} s; is the robot the same mentorguide version?"
            )
        reply = from_claim_reply(data)
        if not reply.granted:
            raise RobotBusy(
                f"zenoh robot {k.robot!r} at {self.endpoint} is driven by another controller: "
                f"{reply.owner} ({reply.owner_name or 'no name'}); one controller at a time "
                "(SPEC §12): stop that controller first (its claim ends when its session "
                "does), or drive another robot",
                owner=reply.owner,
            )
        self._claimed = True

    def _watch_liveliness(self) -> None:
        zenoh = import_zenoh()

        def on_sample(sample: Any) -> None:
            alive = sample.kind == zenoh.SampleKind.PUT
            self._bridge.call(self._set_alive, alive)

        self._live_sub = self.session.liveliness().declare_subscriber(
            self.keys.alive, on_sample, history=True
        )

    def _set_alive(self, alive: bool) -> None:
        self._alive = alive
        if alive:
            self._lost.clear()
            self._back.set()
        else:
            self._back.clear()
            self._lost.set()
            for queue in self._pending.values():
                queue.put_nowait(("gone", None))

    @property
    def alive(self) -> bool:
        """Whether the robot's liveliness token is present right now."""
        return self._alive and not self._closed

    def lost_error(self) -> RobotLost:
        """The error that says this robot went away (and what to do)."""
        return RobotLost(
            f"zenoh robot {self.keys.robot!r} at {self.endpoint} went away (its liveliness "
            f"token {self.keys.alive} disappeared); check the robot and the link, or restart "
            f"it (mentorguide sim-robot --zenoh {self.endpoint})"
        )

    async def wait_lost(self) -> RobotLost:
        """Return when the robot's liveliness token disappears (at once if it has)."""
        await self._lost.wait()
        return self.lost_error()

    async def wait_alive(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the robot to be back; claim it again if it was
        claimed (:class:`RobotBusy` when another controller got it first)."""
        if not self._alive:
            try:
                async with asyncio.timeout(timeout):
                    await self._back.wait()
            except TimeoutError:
                return False
            if self._claimed:
                await self.claim()
        return self.alive

    async def _lost_within(self, seconds: float) -> bool:
        """Whether the robot is, or within ``seconds`` turns out to be, lost."""
        try:
            async with asyncio.timeout(seconds):
                await self._lost.wait()
        except TimeoutError:
            return False
        return True

    def _where(self, command: Command) -> str:
        return (
            f"zenoh robot {self.keys.robot!r} at {self.endpoint}, {command.kind} on agent "
            f"{command.agent!r} (action {command.action_id!r})"
        )

    # ------------------------------------------------------------------ Actuator

    async def perform(self, command: Command, on_progress: ProgressCallback) -> None:
        """Send ``command``, stream its progress, return on completion."""
        zenoh = import_zenoh()
        if self._closed:
            raise BackendUnavailable(f"{self._where(command)}: the backend was closed")
        if not self._alive:
            raise RobotLost(
                f"{self._where(command)}: the robot process is gone (its liveliness token "
                f"{self.keys.alive} disappeared); " + _ROBOT_HINT.format(endpoint=self.endpoint)
            )
        queue: asyncio.Queue[tuple[str, bytes | None]] = asyncio.Queue()
        self._pending[command.action_id] = queue
        bridge = self._bridge

        def on_reply(reply: Any) -> None:
            if reply.ok is not None:
                bridge.call(queue.put_nowait, ("ok", reply.ok.payload.to_bytes()))
            else:
                bridge.call(queue.put_nowait, ("err", reply.err.payload.to_bytes()))

        def on_drop() -> None:
            bridge.call(queue.put_nowait, ("end", None))

        deadline = command.duration * self.timeout_factor + self.timeout_margin
        try:
            try:
                self.session.get(
                    self.keys.act(command.agent),
                    zenoh.handlers.Callback(on_reply, on_drop),
                    payload=to_command(command, self.controller_id),
                    consolidation=zenoh.ConsolidationMode.NONE,
                    timeout=deadline + self.reply_slack,
                )
            except Exception as exc:  # zenoh.ZError: session closed
                raise BackendUnavailable(f"{self._where(command)}: cannot send ({exc})") from exc
            try:
                await self._follow(command, queue, on_progress)
            except asyncio.CancelledError:
                await self._cancel_remote(command, queue)
                raise
        finally:
            self._pending.pop(command.action_id, None)

    async def _follow(
        self,
        command: Command,
        queue: asyncio.Queue[tuple[str, bytes | None]],
        on_progress: ProgressCallback,
    ) -> None:
        while True:
            what, data = await queue.get()
            if what == "gone":
                raise ActuatorFailed(
                    f"{self._where(command)}: the robot process went away mid-command "
                    f"(liveliness token {self.keys.alive} disappeared); "
                    + _ROBOT_HINT.format(endpoint=self.endpoint)
                )
            if what == "end":
                raise ActuatorFailed(
                    f"{self._where(command)}: the reply stream ended without an outcome "
                    "(robot gone, or the query timed out)"
                )
            assert data is not None
            if what == "err":
                raise ActuatorFailed(
                    f"{self._where(command)}: robot error: {data.decode(errors='replace')}"
                )
            try:
                status = from_act_status(data)
            except BackendError as exc:
                raise ActuatorFailed(f"{self._where(command)}: {exc}") from exc
            if status.kind == "progress":
                on_progress(status.fraction)
            elif status.kind == "complete":
                return
            elif status.kind == "failed":
                raise ActuatorFailed(f"{self._where(command)}: {status.error or 'failed'}")
            elif status.kind == "cancelled":
                raise ActuatorFailed(f"{self._where(command)}: cancelled on the robot side")

    async def _cancel_remote(
        self, command: Command, queue: asyncio.Queue[tuple[str, bytes | None]]
    ) -> None:
        """Tell the robot to stop, then wait (bounded) for its confirmation."""
        with contextlib.suppress(Exception):
            self.session.put(self.keys.cancel, to_cancel(command.action_id, self.controller_id))
        with contextlib.suppress(TimeoutError, asyncio.CancelledError):
            async with asyncio.timeout(self.cancel_timeout):
                while True:
                    what, data = await queue.get()
                    if what in ("gone", "end", "err"):
                        return
                    if data is not None and from_act_status(data).terminal:
                        return

    # ------------------------------------------------------------------ Navigator

    async def navigate(
        self,
        x: float,
        y: float,
        heading_deg: float,
        on_progress: ProgressCallback,
        *,
        speed: float | None = None,
        turn_rate: float | None = None,
    ) -> tuple[float, float, float]:
        """Drive the robot's base (SPEC §10): a ``navigate`` command like the others."""
        self._nav_count += 1
        duration = 120.0
        base = await self.read_pose()
        if base is not None:  # the expected time, for the deadline
            duration = expected_navigation_seconds(
                base, (x, y, heading_deg), speed or 0.4, turn_rate or 45.0
            )
        command = navigate_command(
            f"nav{self._nav_count}-{self.controller_id[:8]}",
            x,
            y,
            heading_deg,
            speed=speed,
            turn_rate=turn_rate,
            duration=duration,
        )
        try:
            await self.perform(command, on_progress)
        except asyncio.CancelledError:
            await self.read_pose()  # the robot confirmed the halt: where did it stop?
            raise
        except ActuatorFailed as exc:
            if not self.alive:
                raise self.lost_error() from exc
            raise NavigationFailed(str(exc), pose=await self.read_pose()) from exc
        self.base_pose = (x, y, heading_deg)
        return (x, y, heading_deg)

    async def read_pose(self, timeout: float = 1.0) -> tuple[float, float, float] | None:
        """The base's pose as the robot reports it on its ``state`` key (None: no answer
        within ``timeout``, or a robot that reports no base); kept in :attr:`base_pose`."""
        try:
            base = (await self.state(timeout)).get("state", {}).get("base")
            pose = (float(base[0]), float(base[1]), float(base[2]))
        except Exception:  # best effort: a gone or silent robot, a malformed state
            return None
        if not all(math.isfinite(v) for v in pose):
            return None
        self.base_pose = pose
        return pose

    async def state(self, timeout: float = 2.0) -> dict[str, Any]:
        """The remote robot's body and command log (``SimState.to_dict()`` and ``log``)."""
        replies = await asyncio.to_thread(_get_one, self.session, self.keys.state, None, timeout)
        if replies is None:
            raise BackendUnavailable(
                f"zenoh robot {self.keys.robot!r} at {self.endpoint}: no answer on "
                f"{self.keys.state} within {timeout:g} s"
            )
        return dict(json.loads(replies))

    # ------------------------------------------------------------------ speech & trace

    def speech(self, clock: Clock) -> ZenohSpeech:
        """The robot's speech service as a SpeechEngine whose events carry ``clock`` times."""
        return ZenohSpeech(self, clock)

    def publish_trace(self, trace: Trace) -> None:
        """Put every event ``trace`` emits from now on, live, on the ``trace`` key."""
        session, key = self.session, self.keys.trace

        def sink(event: TraceEvent) -> None:
            if not self._closed:
                with contextlib.suppress(Exception):
                    session.put(key, to_trace_event(event))

        trace.add_sink(sink)
        self._trace_sinks.append((trace, sink))

    # ------------------------------------------------------------------ closing

    async def aclose(self) -> None:
        """Stop publishing, undeclare, close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for trace, sink in self._trace_sinks:
            with contextlib.suppress(ValueError):
                trace.remove_sink(sink)
        self._trace_sinks.clear()
        for queue in self._pending.values():
            queue.put_nowait(("gone", None))
        entities = [e for e in (self._token, self._live_sub) if e is not None]
        await close_session(self.session, entities)

    async def __aenter__(self) -> ZenohRobot:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()


class ZenohSpeech:
    """The robot's speech service (``speech/say``), seen as a SpeechEngine.

    Events are re-stamped with the local ``clock`` when they arrive: a mark's time is
    when the controller learns it, which is when its action can start. ``prepare``
    asks the robot for the timed plan (so the player can send long actions early).
    """

    def __init__(self, robot: ZenohRobot, clock: Clock, *, timeout: float = 120.0) -> None:
        self.robot = robot
        self.clock = clock
        self.timeout = timeout

    async def prepare(self, utterance: Utterance) -> SpeechPlan:
        r = self.robot
        data = await asyncio.to_thread(
            _get_one, r.session, r.keys.speech_plan, to_utterance(utterance), 5.0
        )
        if data is None:
            raise BackendUnavailable(
                f"zenoh robot {r.keys.robot!r} at {r.endpoint}: no speech plan on "
                f"{r.keys.speech_plan} within 5 s"
            )
        return from_speech_plan(data)

    async def speak(self, utterance: Utterance, listener: SpeechListener) -> None:
        zenoh = import_zenoh()
        r = self.robot
        request_id = uuid.uuid4().hex
        queue: asyncio.Queue[tuple[str, bytes | None]] = asyncio.Queue()
        bridge = LoopBridge()

        def on_reply(reply: Any) -> None:
            ok = reply.ok
            bridge.call(
                queue.put_nowait,
                ("ok", ok.payload.to_bytes())
                if ok is not None
                else ("err", reply.err.payload.to_bytes()),
            )

        def on_drop() -> None:
            bridge.call(queue.put_nowait, ("end", None))

        try:
            r.session.get(
                r.keys.speech_say,
                zenoh.handlers.Callback(on_reply, on_drop),
                payload=to_speech_request(request_id, utterance, r.controller_id),
                consolidation=zenoh.ConsolidationMode.NONE,
                timeout=self.timeout,
            )
        except Exception as exc:
            raise BackendUnavailable(f"zenoh speech at {r.endpoint}: cannot send ({exc})") from exc
        try:
            while True:
                what, data = await queue.get()
                if what == "end":
                    if await r._lost_within(_LOST_GRACE):  # the stream ended: robot gone?
                        raise r.lost_error()
                    raise SpeechError(
                        f"zenoh speech at {r.endpoint}: the robot stopped answering before "
                        "the end of speech"
                    )
                assert data is not None
                if what == "err":
                    raise SpeechError(
                        f"zenoh speech at {r.endpoint}: {data.decode(errors='replace')}"
                    )
                ev = from_speech_event(data)
                listener(SpeechEvent(ev.kind, self.clock.now(), ev.name, ev.offset, ev.length))
                if ev.kind == "end":
                    return
        except asyncio.CancelledError:
            with contextlib.suppress(Exception):
                r.session.put(
                    r.keys.speech_cancel,
                    json.dumps({"v": 1, "id": request_id, "controller": r.controller_id}),
                )
            raise


async def close_session(session: Any, entities: Sequence[Any]) -> None:
    """Undeclare ``entities`` in order (a failure is ignored: the peer may be gone
    already), then close ``session``; in a thread, since zenoh blocks while it closes."""

    def close() -> None:
        for entity in entities:
            with contextlib.suppress(Exception):
                entity.undeclare()
        session.close()

    await asyncio.to_thread(close)


async def open_actuator(
    profile: Profile,
    *,
    endpoint: str = DEFAULT_ENDPOINT,
    robot: str | None = None,
    timeout: float = 3.0,
    cancel_timeout: float = 1.0,
    claim: bool = True,
    controller_name: str | None = None,
    config_file: str | Path | None = None,
    allow_remote: bool = False,
) -> ZenohRobot:
    """The entry point of :func:`mentorguide.backends.open_backend` for ``zenoh``."""
    return await ZenohRobot.connect(
        endpoint,
        robot=robot or robot_id(profile.name),
        timeout=timeout,
        claim=claim,
        name=controller_name,
        config_file=config_file,
        allow_remote=allow_remote,
        cancel_timeout=cancel_timeout,
        timeout_factor=profile.control.timeout_factor,
        timeout_margin=profile.control.timeout_margin,
    )


async def watch_trace(
    endpoint: str = DEFAULT_ENDPOINT,
    *,
    robot: str = "mentor_1",
    config_file: str | Path | None = None,
    allow_remote: bool = False,
) -> AsyncGenerator[TraceEvent, None]:
    """Trace events another process publishes for ``robot``, as they happen.

    ``async for event in watch_trace(...)``; the session closes when the loop ends.
    A watcher only listens: it never claims the robot.
    """
    session: Any = await _open_client(endpoint, config_file=config_file, allow_remote=allow_remote)
    queue: asyncio.Queue[TraceEvent] = asyncio.Queue()
    bridge = LoopBridge()

    def on_sample(sample: Any) -> None:
        with contextlib.suppress(BackendError):
            bridge.call(queue.put_nowait, from_trace_event(sample.payload.to_bytes()))

    sub = session.declare_subscriber(ZenohKeys(robot).trace, on_sample)
    try:
        while True:
            yield await queue.get()
    finally:

        def close() -> None:
            with contextlib.suppress(Exception):
                sub.undeclare()
            session.close()

        await asyncio.to_thread(close)


def _liveliness_present(session: Any, key: str, timeout: float) -> bool:
    return any(reply.ok is not None for reply in session.liveliness().get(key, timeout=timeout))


def _get_one(session: Any, key: str, payload: bytes | None, timeout: float) -> bytes | None:
    """A blocking query (run it in a thread): the first OK reply's payload, or None."""
    for reply in session.get(key, payload=payload, timeout=timeout):
        if reply.ok is not None:
            return bytes(reply.ok.payload.to_bytes())
    return None
