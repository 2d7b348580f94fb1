"""The Zenoh backend, robot side: serves a simulated robot (and its voice) to controllers.

:class:`ZenohRobotServer` opens a *peer* session listening on one endpoint (loopback by
default, no scouting), declares the queryables and subscribers of
:mod:`mentorguide.backends.conversions.zenoh`, and finally a liveliness token, so a
controller that sees the token knows the robot is ready. Each action query runs
``SimRobot.perform`` as an asyncio task that replies ``accepted``, one ``progress``
per step and one terminal status, then drops the query (which ends the stream on the
controller). A ``cancel`` message cancels that task: the simulated motion stops where it
is and the query is answered ``cancelled``. Speech requests run a speech engine (the
timing model by default) and stream its events as replies.

One owner at a time (SPEC §12): the first live controller that claims the robot (the
``claim`` query, or its first command) owns it; commands, speech and cancels from any
other controller are refused with an error naming the owner. The claim ends when the
owner's liveliness token ends (its process exits or dies), and the owner's running
commands are cancelled then.

Zenoh calls back on its own threads; each callback only hands its work to the loop.
Used by ``mentorguide sim-robot --zenoh``; it runs in real time.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections import deque
from pathlib import Path
from typing import Any

from mentorguide.backends._bridge import LoopBridge
from mentorguide.backends.conversions.zenoh import (
    ActStatus,
    Claim,
    ZenohKeys,
    command_controller,
    from_cancel,
    from_claim,
    from_command,
    from_speech_request,
    from_utterance,
    message_controller,
    navigate_goal,
    robot_id,
    to_act_status,
    to_claim_reply,
    to_speech_event,
    to_speech_plan,
)
from mentorguide.backends.sim import SimRobot
from mentorguide.backends.zenoh import (
    DEFAULT_ENDPOINT,
    close_session,
    import_zenoh,
    zenoh_config,
    zenoh_error_text,
)
from mentorguide.errors import BackendError, BackendUnavailable
from mentorguide.protocols import Command, SpeechEngine, SpeechEvent, Utterance

__all__ = ["ZenohRobotServer"]


class ZenohRobotServer:
    """Serves ``robot`` (and ``speech``) over Zenoh on ``endpoint`` until closed.

    ``async with ZenohRobotServer(robot, speech, endpoint=...) as server: ...``.
    ``robot_id`` defaults to the profile name as a key-safe id (``mentor_1``).
    A non-loopback ``endpoint`` needs ``allow_remote``; ``config_file`` is a Zenoh
    JSON5 configuration (TLS, access control). :attr:`owner` is the controller that
    owns the robot now (None: free).
    """

    def __init__(
        self,
        robot: SimRobot,
        speech: SpeechEngine | None = None,
        *,
        endpoint: str = DEFAULT_ENDPOINT,
        robot_id: str | None = None,
        config_file: str | Path | None = None,
        allow_remote: bool = False,
        claim_check: float = 2.0,
        connect: bool = False,
    ) -> None:
        self.robot = robot
        self.speech = speech
        self.endpoint = endpoint
        self.config_file = config_file
        self.allow_remote = allow_remote
        self.claim_check = claim_check
        self.owner: str | None = None
        self.owner_name = ""
        self._live: set[str] = set()  # controllers whose liveliness token is present
        self.connect = connect
        """Connect to a router at ``endpoint`` as a client (a fleet) instead of listening."""
        self.keys = ZenohKeys(robot_id or _default_id(robot))
        self._session: Any = None
        self._declared: list[Any] = []
        self._acts: dict[str, asyncio.Task[None]] = {}
        self._owners: dict[str, str] = {}  # action id → controller id
        self._speeches: dict[str, asyncio.Task[None]] = {}
        self._early_cancels: deque[str] = deque(maxlen=256)
        self._bridge: LoopBridge | None = None

    # ------------------------------------------------------------------ lifecycle

    async def start(self) -> None:
        """Open the session, declare everything, then the liveliness token."""
        zenoh = import_zenoh()
        self._bridge = LoopBridge()
        config = zenoh_config(
            mode="client" if self.connect else "peer",
            listen=[] if self.connect else [self.endpoint],
            connect=[self.endpoint] if self.connect else [],
            config_file=self.config_file,
            allow_remote=self.allow_remote,
        )
        try:
            self._session = await asyncio.to_thread(zenoh.open, config)
        except Exception as exc:  # zenoh.ZError: address in use, bad endpoint
            if self.connect:
                raise BackendUnavailable(
                    f"zenoh robot server: no router answers at {self.endpoint} "
                    f"({zenoh_error_text(exc)}); start one: mentorguide router --listen "
                    f"{self.endpoint}"
                ) from exc
            raise BackendUnavailable(
                f"zenoh robot server: cannot listen on {self.endpoint} "
                f"({zenoh_error_text(exc)}); is another robot already running there? Pick a "
                "free port with --zenoh tcp/127.0.0.1:PORT"
                + (
                    f", or check what --zenoh-config {self.config_file} sets"
                    if self.config_file is not None
                    else ""
                )
            ) from exc
        s = self._session
        k = self.keys
        self._declared = [
            s.declare_queryable(k.act_all, self._on_act),
            s.declare_subscriber(k.cancel, self._on_cancel),
            s.declare_queryable(k.state, self._on_state),
            s.declare_queryable(k.speech_say, self._on_say),
            s.declare_queryable(k.speech_plan, self._on_plan),
            s.declare_subscriber(k.speech_cancel, self._on_speech_cancel),
            s.declare_queryable(k.claim, self._on_claim),
            s.liveliness().declare_subscriber(k.controller_all, self._on_controller, history=True),
        ]
        self._declared.append(s.liveliness().declare_token(k.alive))

    async def aclose(self) -> None:
        """Cancel running commands and speech, undeclare, close the session."""
        tasks = [*self._acts.values(), *self._speeches.values()]
        for task in tasks:
            task.cancel()
        if tasks:
            await asyncio.gather(*tasks, return_exceptions=True)
        session, declared = self._session, self._declared
        self._session, self._declared = None, []
        if session is None:
            return
        await close_session(session, declared[::-1])

    async def __aenter__(self) -> ZenohRobotServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def _post(self, fn: Any, *args: Any) -> None:
        assert self._bridge is not None
        self._bridge.call(fn, *args)

    # ------------------------------------------------------------------ ownership

    def _on_claim(self, query: Any) -> None:  # zenoh thread
        try:
            controller, name = from_claim(query.payload.to_bytes() if query.payload else b"")
        except BackendError as exc:
            _refuse(query, str(exc))
            return
        self._post(self._claim, query, controller, name)

    def _claim(self, query: Any, controller: str, name: str) -> None:
        granted = self._take(controller, name)
        assert self.owner is not None
        _reply(query, to_claim_reply(Claim(granted, self.owner, self.owner_name)))
        with contextlib.suppress(Exception):
            query.drop()

    def _take(self, controller: str, name: str = "") -> bool:
        """Give the robot to ``controller`` if it is free (or already its); whether it is."""
        if self.owner is not None and self.owner != controller:
            return False
        if self.owner is None:
            self.owner, self.owner_name = controller, name
            if controller not in self._live:  # its token has not reached us yet: make sure
                asyncio.get_running_loop().call_later(
                    self.claim_check, self._check_owner_alive, controller
                )
        elif name:
            self.owner_name = name
        return True

    def _check_owner_alive(self, controller: str) -> None:
        """A claim whose liveliness token never arrived is no claim (the process died)."""
        if self.owner == controller and controller not in self._live:
            self._release(controller)

    def _release(self, controller: str) -> None:
        if self.owner == controller:
            self.owner, self.owner_name = None, ""

    def refusal(self, controller: str | None) -> str | None:
        """Why a message from ``controller`` is refused (None: it is the owner, or the
        robot is free and it becomes the owner)."""
        if self.owner is None:
            if controller is not None:
                self._take(controller)
            return None
        if controller == self.owner:
            return None
        return (
            f"robot {self.keys.robot!r} is driven by controller {self.owner} "
            f"({self.owner_name or 'no name'}); one controller at a time (SPEC §12): "
            f"this one ({controller or 'unnamed'}) is refused until that one's session ends"
        )

    # ------------------------------------------------------------------ actions

    def _on_act(self, query: Any) -> None:  # zenoh thread
        try:
            data = query.payload.to_bytes() if query.payload else b""
            command = from_command(data)
            owner = command_controller(data)
        except BackendError as exc:
            _refuse(query, str(exc))
            return
        self._post(self._start_act, query, command, owner)

    def _on_controller(self, sample: Any) -> None:  # zenoh thread
        zenoh = import_zenoh()
        controller = str(sample.key_expr).rsplit("/", 1)[-1]
        if sample.kind == zenoh.SampleKind.DELETE:
            self._post(self._controller_gone, controller)
        else:
            self._post(self._live.add, controller)

    def _controller_gone(self, controller_id: str) -> None:
        """A controller vanished (it exited or died): stop every command it had running,
        and its claim on the robot ends."""
        self._live.discard(controller_id)
        for aid, owner in list(self._owners.items()):
            if owner == controller_id:
                self._cancel(aid)
        self._release(controller_id)

    def _start_act(self, query: Any, command: Command, owner: str | None = None) -> None:
        aid = command.action_id
        refused = self.refusal(owner)
        if refused is not None:
            _reply(query, to_act_status(ActStatus(aid, "failed", error=refused)))
            query.drop()
            return
        if aid in self._early_cancels:
            self._early_cancels.remove(aid)
            _reply(query, to_act_status(ActStatus(aid, "cancelled")))
            query.drop()
            return
        if aid in self._acts:
            _reply(query, to_act_status(ActStatus(aid, "failed", error="duplicate action id")))
            query.drop()
            return
        task = asyncio.create_task(self._run_act(query, command), name=f"act {aid}")
        task.add_done_callback(lambda t: self._act_done(t, query, aid))
        self._acts[aid] = task
        if owner is not None:
            self._owners[aid] = owner

    def _act_done(self, task: asyncio.Task[None], query: Any, aid: str) -> None:
        """A task cancelled before it ever ran never replied: answer for it."""
        if self._acts.get(aid) is task:
            del self._acts[aid]
            self._owners.pop(aid, None)
        if task.cancelled():  # _run_act itself never ends cancelled
            _reply(query, to_act_status(ActStatus(aid, "cancelled")))
            with contextlib.suppress(Exception):
                query.drop()

    async def _run_act(self, query: Any, command: Command) -> None:
        aid = command.action_id
        fraction = 0.0

        def progress(f: float) -> None:
            nonlocal fraction
            fraction = f
            _reply(query, to_act_status(ActStatus(aid, "progress", f)))

        _reply(query, to_act_status(ActStatus(aid, "accepted")))
        try:
            if command.kind == "navigate":  # the base (SPEC §10), outside the forest
                x, y, heading, speed, turn_rate = navigate_goal(command)
                await self.robot.navigate(x, y, heading, progress, speed=speed, turn_rate=turn_rate)
            else:
                await self.robot.perform(command, progress)
            status = ActStatus(aid, "complete", 1.0)
        except asyncio.CancelledError:
            status = ActStatus(aid, "cancelled", fraction)
        except Exception as exc:  # ActuatorFailed and anything the simulation raised
            status = ActStatus(aid, "failed", fraction, error=str(exc))
        finally:
            self._acts.pop(aid, None)
            self._owners.pop(aid, None)
        _reply(query, to_act_status(status))
        with contextlib.suppress(Exception):
            query.drop()

    def _on_cancel(self, sample: Any) -> None:  # zenoh thread
        with contextlib.suppress(BackendError):
            data = sample.payload.to_bytes()
            self._post(self._owner_cancel, from_cancel(data), message_controller(data))

    def _owner_cancel(self, action_id: str, controller: str | None) -> None:
        """Only the owner cancels (another controller's ``a1`` is not the owner's)."""
        if self.owner is None or controller == self.owner:
            self._cancel(action_id)

    def _cancel(self, action_id: str) -> None:
        task = self._acts.get(action_id)
        if task is not None:
            task.cancel()
        else:  # the cancel overtook its command (different zenoh threads)
            self._early_cancels.append(action_id)

    def _on_state(self, query: Any) -> None:  # zenoh thread
        self._post(self._reply_state, query)

    def _reply_state(self, query: Any) -> None:
        body = {
            "robot": self.keys.robot,
            "state": self.robot.state.to_dict(),
            "log": [
                {
                    "action_id": e.command.action_id,
                    "agent": e.command.agent,
                    "kind": e.command.kind,
                    "name": e.command.name,
                    "outcome": e.outcome,
                    "fraction": e.fraction,
                }
                for e in self.robot.log
            ],
        }
        _reply(query, json.dumps(body).encode())
        query.drop()

    # ------------------------------------------------------------------ speech

    def _on_say(self, query: Any) -> None:  # zenoh thread
        try:
            data = query.payload.to_bytes() if query.payload else b""
            request_id, utterance = from_speech_request(data)
            controller = message_controller(data, "speech request")
        except BackendError as exc:
            _refuse(query, str(exc))
            return
        self._post(self._start_say, query, request_id, utterance, controller)

    def _start_say(
        self, query: Any, request_id: str, utterance: Utterance, controller: str | None = None
    ) -> None:
        refused = self.refusal(controller)
        if refused is not None:
            _refuse(query, refused)
            return
        task = asyncio.create_task(
            self._run_say(query, request_id, utterance), name=f"speech {request_id}"
        )
        task.add_done_callback(lambda t: self._say_done(t, query, request_id))
        self._speeches[request_id] = task

    def _say_done(self, task: asyncio.Task[None], query: Any, request_id: str) -> None:
        if self._speeches.get(request_id) is task:
            del self._speeches[request_id]
        if task.cancelled():  # cancelled before it ran: end the stream
            with contextlib.suppress(Exception):
                query.drop()

    async def _run_say(self, query: Any, request_id: str, utterance: Utterance) -> None:
        def listener(event: SpeechEvent) -> None:
            _reply(query, to_speech_event(event))

        try:
            if self.speech is None:
                raise BackendError("this robot was started without a speech engine")
            await self.speech.speak(utterance, listener)
        except asyncio.CancelledError:
            pass
        except Exception as exc:
            with contextlib.suppress(Exception):
                query.reply_err(f"speech failed on the robot: {exc}")
        finally:
            self._speeches.pop(request_id, None)
            with contextlib.suppress(Exception):
                query.drop()

    def _on_plan(self, query: Any) -> None:  # zenoh thread
        try:
            utterance = from_utterance(query.payload.to_bytes() if query.payload else b"")
        except BackendError as exc:
            _refuse(query, str(exc))
            return
        self._post(self._start_plan, query, utterance)

    def _start_plan(self, query: Any, utterance: Utterance) -> None:
        task = asyncio.create_task(self._run_plan(query, utterance))
        self._speeches[f"plan-{id(task)}"] = task
        task.add_done_callback(lambda _t: self._speeches.pop(f"plan-{id(task)}", None))

    async def _run_plan(self, query: Any, utterance: Utterance) -> None:
        try:
            prepare = getattr(self.speech, "prepare", None)
            if prepare is None:
                raise BackendError("the robot's speech engine cannot plan ahead")
            _reply(query, to_speech_plan(await prepare(utterance)))
        except Exception as exc:
            with contextlib.suppress(Exception):
                query.reply_err(str(exc))
        finally:
            with contextlib.suppress(Exception):
                query.drop()

    def _on_speech_cancel(self, sample: Any) -> None:  # zenoh thread
        with contextlib.suppress(Exception):
            message = json.loads(sample.payload.to_bytes())
            request_id = str(message["id"])
            controller = message.get("controller")
            self._post(self._cancel_speech, request_id, controller)

    def _cancel_speech(self, request_id: str, controller: str | None = None) -> None:
        if self.owner is not None and controller is not None and controller != self.owner:
            return
        task = self._speeches.get(request_id)
        if task is not None:
            task.cancel()


def _reply(query: Any, payload: bytes) -> None:
    """Reply on the query's own key; a query the controller gave up on is ignored."""
    with contextlib.suppress(Exception):
        query.reply(query.key_expr, payload)


def _refuse(query: Any, message: str) -> None:
    """Answer a query with an error (a bad request, or not the owner's) and end it."""
    with contextlib.suppress(Exception):
        query.reply_err(message)
    query.drop()


def _default_id(robot: SimRobot) -> str:
    return robot_id(robot.profile.name)
