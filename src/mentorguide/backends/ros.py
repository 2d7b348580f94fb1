"""The ROS 1 backend, controller side: MENTOR-1's action interfaces as an Actuator.

:class:`RosRobot` sends each :class:`~mentorguide.protocols.Command` as a goal of the
action that performs it (``move_limbs_to_pose``, ``play_pose_animation``, ``set_face``,
``look_at``, ``point_at``, ``turn_torso``; see
:mod:`mentorguide.backends.conversions.ros`), reports its feedback as progress, and
cancels the goal when ``perform`` is cancelled (waiting a bounded time for the robot
to confirm). :class:`RosSpeech` drives the speech action ``/sol`` (SSML with marks;
feedback carries the mark reached). Action classes are generated at run time from the
shipped ``.action`` files (:mod:`mentorguide.backends.ros_msgs`).

rospy is not asyncio: its callbacks arrive on rospy's threads and are handed to the
loop with ``call_soon_threadsafe``; blocking calls (``wait_for_server``) run in a worker
thread. No master at ``ROS_MASTER_URI`` or no robot serving the actions raises
:class:`~mentorguide.errors.BackendUnavailable` with what to start. A robot that dies
stops publishing its action status; a pending ``perform`` notices within
``dead_after`` seconds and fails with :class:`~mentorguide.errors.ActuatorFailed`, and
:class:`RosRobot` (a :class:`~mentorguide.protocols.RobotLiveness`) reports the robot
lost, so a playing scenario ends ``robot_lost``; when the robot's status comes back
(a restarted ``sim-robot --ros``), it is alive again.
"""

from __future__ import annotations

import asyncio
import contextlib
import http.client
import ipaddress
import json
import math
import os
import sys
import xmlrpc.client
from collections.abc import Callable, MutableMapping
from typing import Any

from mentorguide.backends._bridge import LoopBridge
from mentorguide.backends.conversions.ros import (
    ACTION_TYPES,
    MOVE_BASE,
    from_move_base_feedback,
    from_sol_feedback,
    progress_from_feedback,
    to_goal,
    to_move_base_goal,
    to_sol_text,
)
from mentorguide.backends.ros_msgs import action_types
from mentorguide.errors import (
    ActuatorFailed,
    BackendError,
    BackendUnavailable,
    NavigationFailed,
    RobotBusy,
    RobotLost,
    SpeechError,
)
from mentorguide.profile import Profile
from mentorguide.protocols import (
    Clock,
    Command,
    ProgressCallback,
    SpeechEvent,
    SpeechListener,
    Utterance,
)

__all__ = [
    "INSTALL_HINT",
    "RosRobot",
    "RosSpeech",
    "check_master",
    "dead_nodes",
    "ensure_node",
    "import_rospy",
    "open_actuator",
    "ros_bind_check",
    "xmlrpc_call",
]

INSTALL_HINT = (
    "apt-get install -y --no-install-recommends ros-core python3-rospy python3-actionlib "
    "python3-genpy, then make /usr/lib/python3/dist-packages importable from the venv "
    "(a .pth file holding that path)"
)
_ROBOT_HINT = "start the robot first: mentorguide sim-robot --ros"
_DONE_STATES = {2: "preempted", 3: "succeeded", 4: "aborted", 5: "rejected", 8: "recalled"}
_HALTING = frozenset({2, 6, 7, 8})  # GoalStatus PREEMPTED, PREEMPTING, RECALLING, RECALLED
HALT_FEEDBACK_WAIT = 0.25
"""Seconds a cancelled ``move_base`` goal waits, after its end, for the feedback its
halting base sends (the pose it stopped at); without one, its last feedback counts."""


def import_rospy() -> Any:
    """``rospy`` (with actionlib), or :class:`BackendUnavailable` with the install line."""
    try:
        import actionlib
        import rospy
    except ImportError as exc:
        raise BackendUnavailable(
            f"backend 'ros': rospy/actionlib cannot be imported ({exc}); install: {INSTALL_HINT}"
        ) from exc
    del actionlib
    return rospy


def master_uri() -> str:
    return os.environ.get("ROS_MASTER_URI", "http://127.0.0.1:11311")


class _TimeoutTransport(xmlrpc.client.Transport):
    """XML-RPC over HTTP with a socket timeout (never the process-wide default)."""

    def __init__(self, timeout: float) -> None:
        super().__init__()
        self._timeout = timeout

    def make_connection(self, host: Any) -> http.client.HTTPConnection:
        conn = super().make_connection(host)
        conn.timeout = self._timeout
        return conn


def xmlrpc_call(uri: str, method: str, *args: Any, timeout: float = 1.0) -> Any:
    """One XML-RPC call to a ROS master or node, bounded by ``timeout`` (blocking)."""
    proxy = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport(timeout))
    return getattr(proxy, method)(*args)


def check_master(timeout: float = 2.0) -> None:
    """Raise :class:`BackendUnavailable` unless a ROS master answers (blocking)."""
    import_rospy()
    uri = master_uri()
    try:
        code, message, _pid = xmlrpc_call(uri, "getPid", "/mentorguide", timeout=timeout)
        if code != 1:
            raise RuntimeError(message)
    except Exception as exc:
        raise BackendUnavailable(
            f"ROS master {uri}: not reachable ({exc}); start one with: roscore "
            "(ROS_MASTER_URI=http://127.0.0.1:11311 ROS_IP=127.0.0.1)"
        ) from exc


def dead_nodes(nodes: set[str], timeout: float = 1.0) -> set[str]:
    """Which of these node names no longer answer (blocking; a killed node stays
    registered with the master, so each node is pinged)."""
    dead: set[str] = set()
    for node in nodes:
        try:
            code, _msg, node_uri = xmlrpc_call(
                master_uri(), "lookupNode", "/mentorguide", node, timeout=timeout
            )
            if code != 1:
                raise RuntimeError("unknown node")
            xmlrpc_call(node_uri, "getPid", "/mentorguide", timeout=timeout)
        except Exception:
            dead.add(node)
    return dead


_node_name: str | None = None


def _is_loopback_host(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def ros_bind_check(env: MutableMapping[str, str], *, allow_remote: bool) -> str | None:
    """Loopback by default (SPEC §12): rospy binds its XML-RPC and TCPROS servers to
    every interface unless ROS_IP / ROS_HOSTNAME is a loopback address, so with neither
    set ``ROS_IP=127.0.0.1`` is put in ``env``. A non-loopback one raises
    :class:`BackendUnavailable` unless ``allow_remote``; then the warning is returned."""
    host = env.get("ROS_IP") or env.get("ROS_HOSTNAME")
    if not host:
        env["ROS_IP"] = "127.0.0.1"
        return None
    if _is_loopback_host(host):
        return None
    which = "ROS_IP" if env.get("ROS_IP") else "ROS_HOSTNAME"
    if not allow_remote:
        raise BackendUnavailable(
            f"{which}={host}: not a loopback address, and ROS goals are not authenticated "
            "(SPEC §12); to serve or drive the robot over the network anyway pass "
            "--allow-remote, else set ROS_IP=127.0.0.1"
        )
    return (
        f"warning: ROS node reachable on {which}={host}: anyone on that network can send "
        "the robot goals (ROS 1 goals are not authenticated; keep it on a trusted network)"
    )


def ensure_node(name: str, *, allow_remote: bool = False) -> str:
    """Initialise this process's one rospy node (no signal handlers), listening on
    loopback unless ``allow_remote`` (see :func:`ros_bind_check`); returns its name."""
    global _node_name
    rospy = import_rospy()
    if _node_name is None:
        warning = ros_bind_check(os.environ, allow_remote=allow_remote)
        if warning is not None:
            print(f"mentorguide: {warning}", file=sys.stderr)
        rospy.init_node(name, anonymous=True, disable_signals=True)
        _node_name = str(rospy.get_name())
    return _node_name


def _fields(msg: Any) -> dict[str, Any]:
    return {slot: getattr(msg, slot) for slot in msg.__slots__}


def _msg_dict(msg: Any) -> Any:
    """A ROS message as nested dicts (for the pure conversions)."""
    slots = getattr(msg, "__slots__", None)
    if slots is None:
        return msg
    return {slot: _msg_dict(getattr(msg, slot)) for slot in slots}


def _fill(msg: Any, fields: dict[str, Any]) -> Any:
    """Set nested ``fields`` on a ROS message; returns the message."""
    for key, value in fields.items():
        if isinstance(value, dict):
            _fill(getattr(msg, key), value)
        else:
            setattr(msg, key, value)
    return msg


class RosRobot:
    """A robot serving MENTOR-1's actions (``mentorguide sim-robot --ros``)."""

    def __init__(
        self,
        profile: Profile,
        clients: dict[str, Any],
        *,
        namespace: str = "",
        cancel_timeout: float = 1.0,
        dead_after: float = 2.0,
    ) -> None:
        self.profile = profile
        self.clients = clients
        self.namespace = namespace
        self.cancel_timeout = cancel_timeout
        self.dead_after = dead_after
        self._bridge = LoopBridge()
        self._last_status: dict[str, float] = {}
        self._subs: list[Any] = []
        self._closed = False
        pose = profile.tags.get("pose")
        self._nominal_pose = float(pose.duration) if pose is not None and pose.duration else 1.0
        self.move_base: Any = None
        """The ``move_base`` action client, when the robot serves one (navigation)."""
        self.base_pose: tuple[float, float, float] | None = None
        """The base's pose from the last ``move_base`` feedback of our goal
        (``base_position``): where a cancelled or aborted move stopped (tour bearings)."""
        self._nav_goal: str | None = None
        self._nav_halted = asyncio.Event()

    @property
    def can_navigate(self) -> bool:
        return self.move_base is not None

    @classmethod
    async def connect(
        cls,
        profile: Profile,
        *,
        namespace: str = "",
        timeout: float = 5.0,
        cancel_timeout: float = 1.0,
        dead_after: float = 2.0,
        claim: bool = True,
        allow_remote: bool = False,
    ) -> RosRobot:
        """Find the master and the robot's action servers, or ``BackendUnavailable``.

        With ``claim`` (the default) a robot another live controller node owns raises
        :class:`RobotBusy` (its first goal then makes this node the owner); without it
        this is an observer (``state()``), whose goals the robot would refuse.
        """
        rospy = import_rospy()
        import actionlib

        await asyncio.to_thread(check_master, min(timeout, 2.0))
        ensure_node("mentorguide_controller", allow_remote=allow_remote)
        ns = _ns(namespace)
        clients: dict[str, Any] = {}
        for action, type_name in ACTION_TYPES.items():
            clients[action] = actionlib.ActionClient(ns + action, action_types(type_name).action)
        missing: list[str] = []
        for action, client in clients.items():
            ok = await asyncio.to_thread(client.wait_for_server, rospy.Duration(timeout))
            if not ok:
                missing.append(ns + action)
        if missing:
            raise BackendUnavailable(
                f"ROS master {master_uri()}: no robot serves {', '.join(missing)} (waited "
                f"{timeout:g} s); " + _ROBOT_HINT
            )
        self = cls(
            profile, clients, namespace=ns, cancel_timeout=cancel_timeout, dead_after=dead_after
        )
        if claim:
            await self._check_owner(min(timeout, 3.0))
        self.move_base = await _move_base_client(ns, min(timeout, 2.0))
        self._watch_status()
        return self

    async def _check_owner(self, timeout: float) -> None:
        """One controller at a time (SPEC §12): :class:`RobotBusy` when another live
        controller node owns the robot (the robot's latched state names it)."""
        try:
            owner = (await self.state(timeout)).get("owner")
        except BackendUnavailable:
            return  # a robot without a state topic: its goals are judged one by one
        me = ensure_node("mentorguide_controller")
        if not isinstance(owner, str) or owner == me:
            return
        if owner in await asyncio.to_thread(dead_nodes, {owner}):
            return  # it died; the robot ends its claim at its next ping
        raise RobotBusy(
            f"ROS robot {self.namespace or '/'} at {master_uri()} is driven by another "
            f"controller: node {owner}; one controller at a time (SPEC §12): stop that "
            "controller first (its claim ends when its node exits), or drive another robot",
            owner=owner,
        )

    def _watch_status(self) -> None:
        rospy = import_rospy()
        from actionlib_msgs.msg import GoalStatusArray

        loop = self._bridge.loop
        actions = [*self.clients, *([MOVE_BASE] if self.move_base is not None else [])]
        for action in actions:
            self._last_status[action] = loop.time()

            def on_status(_msg: Any, action: str = action) -> None:
                self._bridge.call(self._stamp, action)

            self._subs.append(
                rospy.Subscriber(self.namespace + action + "/status", GoalStatusArray, on_status)
            )
        if self.move_base is not None:
            self._watch_base_feedback()

    def _watch_base_feedback(self) -> None:
        """Every ``move_base`` feedback, straight from its topic: actionlib's client drops
        a feedback that arrives after the goal's result (two topics, no order between
        them), and the one a halting base sends last is the pose it stopped at."""
        rospy = import_rospy()
        from move_base_msgs.msg import MoveBaseActionFeedback

        def on_feedback(msg: Any) -> None:
            fields = _msg_dict(msg.feedback)
            self._bridge.call(self._base_feedback, msg.status.goal_id.id, msg.status.status, fields)

        self._subs.append(
            rospy.Subscriber(
                self.namespace + MOVE_BASE + "/feedback", MoveBaseActionFeedback, on_feedback
            )
        )

    def _base_feedback(self, goal_id: str, status: int, fields: dict[str, Any]) -> None:
        if goal_id != self._nav_goal:
            return
        with contextlib.suppress(BackendError):
            self.base_pose = from_move_base_feedback(fields)
        if status in _HALTING:  # sent after our cancel was accepted: where the base stopped
            self._nav_halted.set()

    def _stamp(self, action: str) -> None:
        self._last_status[action] = self._bridge.loop.time()

    def _where(self, command: Command, action: str) -> str:
        return (
            f"ROS robot at {master_uri()}, {self.namespace}{action}: {command.kind} on agent "
            f"{command.agent!r} (action {command.action_id!r})"
        )

    # ------------------------------------------------------------------ Actuator

    async def perform(self, command: Command, on_progress: ProgressCallback) -> None:
        action, fields = to_goal(command, nominal_pose_duration=self._nominal_pose)
        where = self._where(command, action)
        if self._closed:
            raise BackendUnavailable(f"{where}: the backend was closed")
        goal = action_types(ACTION_TYPES[action]).goal(**fields)
        gh, queue = self._send_goal(self.clients[action], goal, _fields)
        try:
            await self._follow(command, action, gh, queue, on_progress, where)
        except asyncio.CancelledError:
            await self._cancel_goal(gh, queue)
            raise

    def _done_state(self, gh: Any) -> int | None:
        import actionlib

        if gh.get_comm_state() != actionlib.CommState.DONE:
            return None
        return int(gh.get_goal_status())

    def _send_goal(
        self, client: Any, goal: Any, feedback: Callable[[Any], Any]
    ) -> tuple[Any, asyncio.Queue[tuple[str, Any]]]:
        """Send ``goal``; its transitions and its feedback (read by ``feedback``) come
        through the queue on the loop, since actionlib calls back on its own threads."""
        queue: asyncio.Queue[tuple[str, Any]] = asyncio.Queue()
        bridge = self._bridge

        def on_transition(gh: Any) -> None:
            bridge.call(queue.put_nowait, ("transition", gh))

        def on_feedback(gh: Any, msg: Any) -> None:
            bridge.call(queue.put_nowait, ("feedback", feedback(msg)))

        return client.send_goal(goal, on_transition, on_feedback), queue

    async def _next(
        self,
        gh: Any,
        queue: asyncio.Queue[tuple[str, Any]],
        action: str,
        lost: Callable[[], Exception],
    ) -> tuple[str, Any]:
        """The goal's next ``("feedback", fields)`` or its end ``("done", status)``;
        ``lost()`` is raised once ``action`` has published no status for ``dead_after``."""
        loop = self._bridge.loop
        while True:
            try:
                what, data = await _get(queue, self.dead_after / 2)
            except TimeoutError:
                if loop.time() - self._last_status[action] > self.dead_after:
                    raise lost() from None
                continue
            if what == "feedback":
                return what, data
            status = self._done_state(gh)
            if status is not None:
                return "done", status

    async def _cancel_goal(self, gh: Any, queue: asyncio.Queue[tuple[str, Any]]) -> None:
        """Cancel the goal and give the robot ``cancel_timeout`` to settle it, so that the
        body is free when the caller's cancel goes on."""
        with contextlib.suppress(Exception):
            gh.cancel()
        with contextlib.suppress(TimeoutError, asyncio.CancelledError, ActuatorFailed):
            async with asyncio.timeout(self.cancel_timeout):
                while True:
                    what, _ = await queue.get()
                    if what == "transition" and self._done_state(gh) is not None:
                        break

    async def _follow(
        self,
        command: Command,
        action: str,
        gh: Any,
        queue: asyncio.Queue[tuple[str, Any]],
        on_progress: ProgressCallback,
        where: str,
    ) -> None:
        def lost() -> Exception:
            return ActuatorFailed(
                f"{where}: the robot went away mid-command (no action status for "
                f"{self.dead_after:g} s); " + _ROBOT_HINT
            )

        last = 0.0
        while True:
            what, data = await self._next(gh, queue, action, lost)
            if what == "feedback":
                last = progress_from_feedback(action, data, command.duration)
                on_progress(last)
                continue
            status = data
            if status == 3:
                if last < 1.0:  # the result can overtake the last feedback (two topics)
                    on_progress(1.0)
                return
            text = gh.get_goal_status_text() or ""
            result = gh.get_result()
            message = getattr(result, "message", "") if result is not None else ""
            raise ActuatorFailed(
                f"{where}: goal {_DONE_STATES.get(status, status)} by the robot"
                + (f": {message or text}" if (message or text) else "")
            )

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
        """Drive the base with the standard ``move_base`` action (SPEC §10); the speeds
        are the robot's own (``move_base`` carries none)."""
        from move_base_msgs.msg import MoveBaseGoal

        where = f"ROS robot at {master_uri()}, {self.namespace}{MOVE_BASE}: goal ({x:.2f}, {y:.2f}, {heading_deg:.0f}°)"
        if self._closed:
            raise BackendUnavailable(f"{where}: the backend was closed")
        if self.move_base is None:
            raise BackendUnavailable(
                f"{where}: the robot serves no {self.namespace}{MOVE_BASE} action"
            )
        goal = _fill(MoveBaseGoal(), to_move_base_goal(x, y, heading_deg))
        self._nav_halted.clear()
        gh, queue = self._send_goal(self.move_base, goal, _msg_dict)
        with contextlib.suppress(AttributeError):
            self._nav_goal = str(gh.comm_state_machine.action_goal.goal_id.id)

        def lost() -> Exception:
            return BackendUnavailable(
                f"{where}: the robot went away (no action status for "
                f"{self.dead_after:g} s); " + _ROBOT_HINT
            )

        start: tuple[float, float, float] | None = None
        try:
            while True:
                what, data = await self._next(gh, queue, MOVE_BASE, lost)
                if what == "feedback":
                    pose = from_move_base_feedback(data)
                    start = start or pose
                    total = math.hypot(x - start[0], y - start[1])
                    left = math.hypot(x - pose[0], y - pose[1])
                    on_progress(1.0 - left / total if total > 1e-6 else 0.0)
                    continue
                status = data
                if status == 3:
                    on_progress(1.0)
                    self.base_pose = (x, y, heading_deg)
                    return (x, y, heading_deg)
                text = gh.get_goal_status_text() or ""
                raise NavigationFailed(
                    f"{where}: {_DONE_STATES.get(status, status)} by the robot"
                    + (f": {text}" if text else ""),
                    pose=self.base_pose,  # its last feedback (one feedback period old at most)
                )
        except asyncio.CancelledError:
            await self._cancel_goal(gh, queue)
            # the base's pose once it halted: a feedback sent while the goal was being
            # preempted (bounded: a move_base that sends none leaves its last feedback)
            with contextlib.suppress(TimeoutError, asyncio.CancelledError):
                async with asyncio.timeout(HALT_FEEDBACK_WAIT):
                    await self._nav_halted.wait()
            raise
        finally:
            self._nav_goal = None

    async def state(self, timeout: float = 3.0) -> dict[str, Any]:
        """The simulated robot's body and log, from its latched state topic."""
        rospy = import_rospy()
        from std_msgs.msg import String

        topic = self.namespace + "mentorguide/state"
        try:
            msg = await asyncio.to_thread(rospy.wait_for_message, topic, String, timeout)
        except Exception as exc:
            raise BackendUnavailable(f"ROS: no state on {topic} within {timeout:g} s") from exc
        return dict(json.loads(msg.data))

    # ------------------------------------------------------------------ RobotLiveness

    @property
    def alive(self) -> bool:
        """Some action status arrived within ``dead_after`` (servers publish it at 5 Hz)."""
        if self._closed or not self._last_status:
            return False
        return self._bridge.loop.time() - max(self._last_status.values()) <= self.dead_after

    def lost_error(self) -> RobotLost:
        return RobotLost(
            f"ROS robot {self.namespace} at {master_uri()} went away (no action status for "
            f"{self.dead_after:g} s); check the robot, or restart it (mentorguide sim-robot "
            f"--ros --robot {self.namespace.strip('/') or 'NS'})"
        )

    async def wait_lost(self) -> RobotLost:
        """Return when no action status has come for ``dead_after`` seconds."""
        while self.alive:
            await asyncio.sleep(self.dead_after / 4)
        return self.lost_error()

    async def wait_alive(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the robot's action status to come back."""
        loop = self._bridge.loop
        deadline = loop.time() + timeout
        while not self.alive and not self._closed and loop.time() < deadline:
            await asyncio.sleep(min(0.1, max(0.0, deadline - loop.time())))
        return self.alive

    def speech(self, clock: Clock) -> RosSpeech:
        """The robot's ``/sol`` speech action as a SpeechEngine on ``clock``."""
        return RosSpeech(self, clock)

    async def aclose(self) -> None:
        """Stop listening to status; the process's rospy node stays (one per process)."""
        if self._closed:
            return
        self._closed = True
        for sub in self._subs:
            with contextlib.suppress(Exception):
                sub.unregister()
        self._subs.clear()

    async def __aenter__(self) -> RosRobot:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()


class RosSpeech:
    """``/sol`` as a SpeechEngine: the robot speaks, its feedback names the marks reached.

    Events are re-stamped with the local ``clock`` on arrival.
    """

    def __init__(self, robot: RosRobot, clock: Clock) -> None:
        self.robot = robot
        self.clock = clock

    async def speak(self, utterance: Utterance, listener: SpeechListener) -> None:
        r = self.robot
        types = action_types(ACTION_TYPES["sol"])
        goal = types.goal(text=to_sol_text(utterance), language=utterance.language)
        gh, queue = r._send_goal(r.clients["sol"], goal, _fields)
        ended = False
        try:
            while True:
                # went away while speaking: the robot is lost
                what, data = await r._next(gh, queue, "sol", r.lost_error)
                if what == "feedback":
                    ev = from_sol_feedback(data)
                    listener(SpeechEvent(ev.kind, self.clock.now(), ev.name, ev.offset, ev.length))
                    ended = ended or ev.kind == "end"
                    continue
                status = data
                if status != 3:
                    raise SpeechError(
                        f"ROS {r.namespace}sol: speech {_DONE_STATES.get(status, status)} by the robot"
                    )
                if not ended:
                    listener(SpeechEvent("end", self.clock.now()))
                return
        except asyncio.CancelledError:
            with contextlib.suppress(Exception):
                gh.cancel()
            raise


async def _move_base_client(ns: str, timeout: float) -> Any:
    """The ``move_base`` action client, or ``None`` when no robot serves it (or its
    messages, Debian ``python3-move-base-msgs``, are not installed)."""
    try:
        import actionlib
        from move_base_msgs.msg import MoveBaseAction
    except ImportError:
        return None
    rospy = import_rospy()
    client = actionlib.ActionClient(ns + MOVE_BASE, MoveBaseAction)
    ok = await asyncio.to_thread(client.wait_for_server, rospy.Duration(timeout))
    return client if ok else None


async def _get(queue: asyncio.Queue[tuple[str, Any]], timeout: float) -> tuple[str, Any]:
    """``queue.get()`` or TimeoutError. Not ``asyncio.wait_for``: on Python 3.11 it can
    swallow a cancel that arrives as the item does, and a cancel must never be lost."""
    async with asyncio.timeout(timeout):
        return await queue.get()


def _ns(namespace: str) -> str:
    ns = namespace.strip("/")
    return f"/{ns}/" if ns else "/"


open_actuator = RosRobot.connect
"""The entry point of :func:`mentorguide.backends.open_backend` for ``ros``: the robot's
own ``connect``, its options unchanged."""
