"""The simulated robot: mentorguide's default backend and its test double at once.

:class:`SimRobot` implements :class:`~mentorguide.protocols.Actuator` without any
hardware. Each :class:`~mentorguide.protocols.Command` runs for ``command.duration``
seconds of *loop* time, in small ``asyncio.sleep`` steps so progress callbacks arrive
along the way; on a :class:`~mentorguide.clock.VirtualEventLoop` a 70-second scenario
therefore simulates in milliseconds. Cancelling ``perform`` stops the motion at once and
leaves the body where it was cut. The same class is served over Zenoh and ROS by
``mentorguide sim-robot``, so the distributed setup runs the very same simulation.

For tests it records every command and its outcome (:attr:`SimRobot.log`), notices two
commands holding one resource at once (:attr:`SimRobot.overlaps`), and injects
:class:`Fault`\\ s: ``fail`` (raise :class:`~mentorguide.errors.ActuatorFailed`),
``hang`` (never answer until cancelled) and ``slow`` (take ``factor`` × longer).

It is also a :class:`~mentorguide.protocols.Navigator` (SPEC §10): :meth:`SimRobot.navigate`
turns in place towards the goal, drives straight, turns to the final heading, at the
tour's speeds, with progress and cancel; :class:`NavFault` makes a goal fail, and
:meth:`SimRobot.lose` makes the whole robot unreachable for a while (every command and
move then raises :class:`~mentorguide.errors.RobotLost`, a ``BackendUnavailable``). It is
a :class:`~mentorguide.protocols.RobotLiveness` too, so a loss ends a playing scenario
``robot_lost`` and a tour can wait for the robot to come back, in virtual time.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from mentorguide.clock import LazyStep, VirtualEventLoop, sleep
from mentorguide.errors import ActuatorFailed, BackendUnavailable, NavigationFailed, RobotLost
from mentorguide.profile import Profile
from mentorguide.protocols import Command, ProgressCallback

__all__ = [
    "COMMAND_KINDS",
    "Fault",
    "FaultKind",
    "LogEntry",
    "NavEntry",
    "NavFault",
    "Outcome",
    "SimRobot",
    "SimState",
    "expected_navigation_seconds",
]

COMMAND_KINDS: frozenset[str] = frozenset(
    {"pose", "anim", "facial", "brows", "eyes", "look", "turn", "point"}
)
"""Every ``Command.kind`` the simulated robot understands."""

_EPSILON = 1e-6
"""Time slack (s): loop timers may fire a little early (a virtual loop keeps time on a grid)."""
_DEADLINE_SLACK = 1e-3
"""How much earlier than a deadline (s) a motion must be due to end for the deadline's
timer to be left out (:meth:`MotionHandle.watch`): far beyond the grid and ``_EPSILON``."""

FaultKind = Literal["fail", "hang", "slow"]
Outcome = Literal["running", "complete", "cancelled", "failed"]


@dataclass(frozen=True)
class Fault:
    """A fault to inject into the commands it matches.

    ``match`` selects commands: a predicate on the :class:`Command`, or a string that
    matches a command's agent or kind, or ``None`` for every command. ``at`` is the
    fraction of the motion after which a ``fail`` fires (0 = at once). ``factor`` is the
    slow-down of ``slow``. ``times`` limits how many commands the fault hits (``None``:
    all of them).
    """

    kind: FaultKind
    match: Callable[[Command], bool] | str | None = None
    factor: float = 3.0
    at: float = 0.0
    times: int | None = None
    message: str = "injected fault"

    def matches(self, command: Command) -> bool:
        if self.match is None:
            return True
        if isinstance(self.match, str):
            return self.match in (command.agent, command.kind)
        return bool(self.match(command))


@dataclass(frozen=True)
class NavFault:
    """A navigation fault: goals within ``radius`` metres of ``goal`` (every goal when
    ``None``) fail after ``at`` of the way; ``times`` limits how many moves it hits."""

    goal: tuple[float, float] | None = None
    times: int | None = None
    at: float = 0.5
    radius: float = 0.05
    message: str = "injected navigation fault"

    def matches(self, x: float, y: float) -> bool:
        return self.goal is None or math.hypot(x - self.goal[0], y - self.goal[1]) <= self.radius


@dataclass
class NavEntry:
    """One move of the base and what became of it."""

    goal: tuple[float, float, float]
    start: tuple[float, float, float]
    started: float
    outcome: Outcome = "running"
    ended: float | None = None
    error: str | None = None


@dataclass
class LogEntry:
    """One command the robot received, and what became of it."""

    command: Command
    started: float
    outcome: Outcome = "running"
    ended: float | None = None
    fraction: float = 0.0
    fault: FaultKind | None = None
    error: str | None = None


@dataclass
class SimState:
    """The simulated body, one field per kind of resource.

    ``poses`` maps each limb leaf (right_arm, left_arm, head) to the last pose it
    reached; a pose on a parent agent (both_arms, head_and_arms) sets all its limb
    leaves. A limb cut mid-motion keeps its last pose and records
    ``partial[limb] = (what, fraction)``; ``partial`` is cleared when a motion of that
    limb completes. ``animating`` names the animation a limb is playing right now.
    ``pointing`` holds the target of an arm that points. ``gaze`` (x, y, z) and
    ``torso_deg`` are continuous and stop where a cut motion left them.
    """

    poses: dict[str, str] = field(default_factory=dict)
    partial: dict[str, tuple[str, float]] = field(default_factory=dict)
    animating: dict[str, str] = field(default_factory=dict)
    pointing: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    expression: str = "neutral"
    brows: str = "neutral"
    eyes: str = "neutral"
    gaze: tuple[float, float, float] | None = None
    torso_deg: float = 0.0
    base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """The base's pose in the room: x, y (m), heading (deg)."""

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready snapshot (used by the remote servers' state query)."""
        return {
            "poses": dict(self.poses),
            "partial": {k: [w, f] for k, (w, f) in self.partial.items()},
            "animating": dict(self.animating),
            "pointing": {k: list(v) for k, v in self.pointing.items()},
            "expression": self.expression,
            "brows": self.brows,
            "eyes": self.eyes,
            "gaze": list(self.gaze) if self.gaze is not None else None,
            "torso_deg": self.torso_deg,
            "base": list(self.base),
        }


class SimRobot:
    """A simulated robot body built from a profile; an :class:`Actuator`.

    ``progress_interval`` is the loop-time step between progress callbacks.
    """

    def __init__(
        self,
        profile: Profile,
        *,
        faults: Sequence[Fault] = (),
        progress_interval: float = 0.25,
        nav_faults: Sequence[NavFault] = (),
        base: tuple[float, float, float] = (0.0, 0.0, 0.0),
        base_speed: float = 0.4,
        base_turn_rate: float = 45.0,
    ) -> None:
        if progress_interval <= 0:
            raise ValueError(f"SimRobot: progress_interval must be > 0 (got {progress_interval})")
        self.profile = profile
        self.progress_interval = progress_interval
        self.faults: list[Fault] = list(faults)
        self._fault_hits: dict[int, int] = {}
        self.nav_faults: list[NavFault] = list(nav_faults)
        self._nav_hits: dict[int, int] = {}
        self.nav_log: list[NavEntry] = []
        self.base_speed = base_speed
        self.base_turn_rate = base_turn_rate
        self._lost: list[tuple[float, float]] = []  # (from, until) in loop time
        self._schedule_waiters: list[asyncio.Future[None]] = []  # woken by lose()
        self.log: list[LogEntry] = []
        self.overlaps: list[tuple[str, str, str]] = []
        """(resource, holding action_id, newcomer action_id) whenever two overlap."""
        self._busy: dict[str, str] = {}
        self._closed = False
        agents = profile.agent_map
        # the agents' specs, read once (a Profile's attributes go through pydantic's
        # __getattr__, never a specialized lookup; a command is checked against them)
        self._agents = agents
        children = profile.children
        # the limb leaves: leaf agents with a pose catalog (plain loops: a robot per play)
        leaves = [n for n, spec in agents.items() if not children[n] and spec.poses]
        self.limbs: dict[str, tuple[str, ...]] = {}
        for name in agents:
            under = (name, *profile.descendants[name])
            self.limbs[name] = tuple([n for n in under if n in leaves])
        self.state = SimState(
            poses={leaf: (agents[leaf].safe_pose or "neutral") for leaf in sorted(leaves)},
            base=base,
        )

    # ------------------------------------------------------------------ helpers

    def _fault_for(self, command: Command) -> Fault | None:
        for i, fault in enumerate(self.faults):
            if not fault.matches(command):
                continue
            hits = self._fault_hits.get(i, 0)
            if fault.times is not None and hits >= fault.times:
                continue
            self._fault_hits[i] = hits + 1
            return fault
        return None

    def _validate(self, command: Command) -> None:
        p = self.profile
        kind = command.kind
        problem: str | None = None  # the message is built only for a command refused
        spec = self._agents.get(command.agent)
        if kind not in COMMAND_KINDS:
            problem = f"kind must be one of {sorted(COMMAND_KINDS)} (got {kind!r})"
        elif spec is None:
            problem = (
                f"no agent {command.agent!r} in the profile (agents: {', '.join(p.agent_map)})"
            )
        else:
            if kind == "pose" and command.name not in spec.poses:
                problem = (
                    f"agent {command.agent!r} has no pose {command.name!r} "
                    f"(poses: {', '.join(spec.poses) or 'none'})"
                )
            elif kind == "anim" and command.name not in spec.animations:
                problem = (
                    f"agent {command.agent!r} has no animation {command.name!r} "
                    f"(animations: {', '.join(spec.animations) or 'none'})"
                )
            elif kind in ("look", "point") and command.target is None:
                problem = f"a {kind} command needs a target (got None)"
            elif kind == "turn" and command.angle_deg is None:
                problem = "a turn command needs angle_deg (got None)"
        if problem is not None:
            raise ActuatorFailed(f"sim robot '{p.name}', command {command.action_id!r}: {problem}")

    # ------------------------------------------------------------------ state

    def _begin(self, command: Command) -> Callable[[float], None]:
        """Start a motion; returns ``apply(fraction)`` that moves the body that far."""
        st = self.state
        leaves = self.limbs.get(command.agent, ())
        kind = command.kind
        if kind == "anim":
            for leaf in leaves:
                st.animating[leaf] = command.name or ""
        if kind in ("pose", "anim", "point"):
            for leaf in leaves:
                st.pointing.pop(leaf, None)
        # one apply per kind (it runs at every tick); built outside this frame, so that
        # each closure's cells are only its own
        if kind in ("pose", "anim", "point"):
            what = f"{kind}:{command.name}" if kind != "point" else "point"
            return _limbs_apply(st, leaves, kind, what, command)
        if kind in ("facial", "brows", "eyes"):
            return _face_apply(st, "expression" if kind == "facial" else kind, command)
        if kind == "look":
            target = command.target
            assert target is not None
            return _look_apply(st, st.gaze, target)
        if kind == "turn":
            angle = command.angle_deg
            assert angle is not None
            return _turn_apply(st, st.torso_deg, angle)
        return _no_apply

    def _cut(self, command: Command) -> None:
        for leaf in self.limbs.get(command.agent, ()):
            self.state.animating.pop(leaf, None)

    # ------------------------------------------------------------------ Actuator

    def _open(self, command: Command, now: float) -> _Motion:
        """What ``perform`` did before its first sleep: log, check, fault, busy, begin."""
        if self._closed:
            raise BackendUnavailable(
                f"sim robot '{self.profile.name}': perform({command.action_id!r}) after aclose(); "
                "open a new SimRobot"
            )
        entry = LogEntry(command, now)
        self.log.append(entry)
        try:
            if self._lost:  # the message is built only when a loss may be on
                self._check_reachable(f"command {command.action_id!r}", now)
            self._validate(command)
        except (ActuatorFailed, BackendUnavailable) as exc:
            entry.outcome, entry.ended, entry.error = "failed", now, str(exc)
            raise
        fault = self._fault_for(command) if self.faults else None
        if fault is not None:
            entry.fault = fault.kind
        for res in command.resources:
            holder = self._busy.get(res)
            if holder is not None:
                self.overlaps.append((res, holder, command.action_id))
            self._busy[res] = command.action_id
        return _Motion(self, command, entry, fault, now)

    async def perform(self, command: Command, on_progress: ProgressCallback) -> None:
        """Execute ``command`` over its duration (loop time), reporting progress."""
        loop = asyncio.get_running_loop()
        motion = self._open(command, loop.time())
        try:
            if motion.hangs:
                await loop.create_future()  # never resolves: only cancellation ends it
            motion.fail_at_once()
            while motion.fraction < 1.0:
                await sleep(motion.delay(loop.time()))
                on_progress(motion.tick(loop.time()))
        except asyncio.CancelledError:
            motion.cancelled(loop.time())
            raise
        except (ActuatorFailed, BackendUnavailable) as exc:
            motion.failed(exc, loop.time())
            raise
        finally:
            motion.release()
        motion.completed(loop.time())

    @property
    def callback_motion(self) -> MotionStarter | None:
        """:meth:`start_motion`, the forest's fast path, when ``perform`` is this class's
        (a subclass that overrides ``perform`` is driven through it)."""
        if type(self).perform is not SimRobot.perform:
            return None
        return self.start_motion

    def start_motion(
        self,
        command: Command,
        on_progress: ProgressCallback,
        on_end: Callable[[BaseException | None], None],
    ) -> MotionHandle:
        """``perform`` driven by loop callbacks instead of a task (no task, future or
        coroutine per action): the same motion, the same loop hops in the same order
        (a step queued at the start, a timer and a queued step per tick), so a trace is
        the same event for event. ``on_end(None)`` on completion, else with the error
        ``perform`` would have raised (``CancelledError`` after :meth:`MotionHandle.cancel`).
        On a :class:`~mentorguide.clock.VirtualEventLoop` each tick's timer is a lazy
        one (:meth:`~mentorguide.clock.VirtualEventLoop.call_lazy_at`): a tick alone at
        its instant costs no loop pass.
        """
        return MotionHandle(self, command, on_progress, on_end)

    def _fail_message(self, command: Command, fault: Fault, fraction: float) -> str:
        return (
            f"sim robot '{self.profile.name}': {command.kind} on agent {command.agent!r} "
            f"(action {command.action_id!r}) failed at {fraction:.0%}: {fault.message}"
        )

    # ------------------------------------------------------------------ reachability

    def lose(self, at: float, seconds: float) -> None:
        """The robot is gone (unreachable) from loop time ``at`` for ``seconds``."""
        self._lost.append((at, at + seconds))
        for fut in self._schedule_waiters:  # wait_lost / wait_alive look again
            if not fut.done():
                fut.set_result(None)
        self._schedule_waiters.clear()

    # RobotLiveness (the player and the tour watch it)

    @property
    def alive(self) -> bool:
        """The robot answers right now (:attr:`available`)."""
        return self.available

    def lost_error(self) -> RobotLost:
        return RobotLost(
            f"sim robot '{self.profile.name}': the robot is not reachable (lost, injected "
            "with SimRobot.lose); the controller waits for it to come back"
        )

    async def wait_lost(self) -> RobotLost:
        """Return when a loss begins (at once during one)."""
        loop = asyncio.get_running_loop()
        while not self._is_lost():
            ahead = [a - loop.time() for a, _ in self._lost if a > loop.time() + _EPSILON]
            await self._wait_schedule(min(ahead) if ahead else None)
        return self.lost_error()

    async def wait_alive(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s (loop time) for the current loss to end."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while self._is_lost() and loop.time() < deadline - _EPSILON:
            now = loop.time()
            ends = [b - now for a, b in self._lost if a <= now + _EPSILON and now < b - _EPSILON]
            await self._wait_schedule(min([deadline - now, *ends]))
        return self.available

    async def _wait_schedule(self, seconds: float | None) -> None:
        """Sleep ``seconds`` (None: for ever), or until :meth:`lose` changes the schedule."""
        fut: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._schedule_waiters.append(fut)
        try:
            if seconds is None:
                await fut
            else:
                with contextlib.suppress(TimeoutError):
                    async with asyncio.timeout(max(0.0, seconds)):
                        await fut
        finally:
            if fut in self._schedule_waiters:
                self._schedule_waiters.remove(fut)

    @property
    def available(self) -> bool:
        """Whether the robot answers right now (not closed, not lost)."""
        return not self._closed and not self._is_lost()

    def _is_lost(self, now: float | None = None) -> bool:
        if not self._lost:
            return False
        if now is None:
            now = asyncio.get_running_loop().time()
        return any(a <= now + _EPSILON and now < b - _EPSILON for a, b in self._lost)

    def _step(self, seconds: float, now: float | None = None) -> float:
        """A sleep step, shortened so that the start of a loss is noticed on time."""
        if not self._lost:
            return seconds
        if now is None:
            now = asyncio.get_running_loop().time()
        ahead = [a - now for a, _ in self._lost if a > now + _EPSILON]
        return min([seconds, *ahead])

    def _check_reachable(self, what: str, now: float | None = None) -> None:
        if self._is_lost(now):
            raise RobotLost(
                f"sim robot '{self.profile.name}': {what}: the robot is not reachable "
                "(lost, injected); the controller waits for it to come back"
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
        """Turn towards ``(x, y)``, drive there, turn to ``heading_deg`` (SPEC §10)."""
        if self._closed:
            raise BackendUnavailable(
                f"sim robot '{self.profile.name}': navigate after aclose(); open a new SimRobot"
            )
        loop = asyncio.get_running_loop()
        v = speed if speed is not None and speed > 0 else self.base_speed
        w = turn_rate if turn_rate is not None and turn_rate > 0 else self.base_turn_rate
        x0, y0, h0 = self.state.base
        entry = NavEntry(goal=(x, y, heading_deg), start=(x0, y0, h0), started=loop.time())
        self.nav_log.append(entry)
        distance = math.hypot(x - x0, y - y0)
        course = math.degrees(math.atan2(y - y0, x - x0)) if distance > 1e-6 else h0
        turn1 = _wrap(course - h0)
        turn2 = _wrap(heading_deg - course)
        t1, t2, t3 = abs(turn1) / w, distance / v, abs(turn2) / w
        total = t1 + t2 + t3

        def pose_at(elapsed: float) -> tuple[float, float, float]:
            if elapsed <= t1:
                f = elapsed / t1 if t1 > 0 else 1.0
                return (x0, y0, _wrap(h0 + turn1 * f))
            if elapsed <= t1 + t2:
                f = (elapsed - t1) / t2 if t2 > 0 else 1.0
                return (x0 + (x - x0) * f, y0 + (y - y0) * f, course)
            f = min(1.0, (elapsed - t1 - t2) / t3) if t3 > 0 else 1.0
            return (x, y, _wrap(course + turn2 * f))

        fault = self._nav_fault_for(x, y)
        start = loop.time()
        try:
            self._check_reachable(f"navigate to ({x:.2f}, {y:.2f})")
            fraction = 0.0
            while fraction < 1.0:
                elapsed = loop.time() - start
                await sleep(self._step(min(self.progress_interval, max(0.0, total - elapsed))))
                elapsed = loop.time() - start
                fraction = 1.0 if elapsed >= total - _EPSILON else elapsed / total
                self.state.base = pose_at(min(elapsed, total))
                self._check_reachable(f"navigate to ({x:.2f}, {y:.2f})")
                if fault is not None and fraction >= fault.at - _EPSILON:
                    raise NavigationFailed(
                        f"sim robot '{self.profile.name}': navigation to ({x:.2f}, {y:.2f}, "
                        f"{heading_deg:.0f}°) failed at {fraction:.0%}: {fault.message}",
                        pose=self.state.base,
                    )
                on_progress(fraction)
        except asyncio.CancelledError:
            self.state.base = pose_at(min(loop.time() - start, total))
            entry.outcome, entry.ended = "cancelled", loop.time()
            raise
        except (NavigationFailed, BackendUnavailable) as exc:
            entry.outcome, entry.ended, entry.error = "failed", loop.time(), str(exc)
            raise
        self.state.base = (x, y, _wrap(heading_deg))
        entry.outcome, entry.ended = "complete", loop.time()
        return self.state.base

    def _nav_fault_for(self, x: float, y: float) -> NavFault | None:
        for i, fault in enumerate(self.nav_faults):
            if not fault.matches(x, y):
                continue
            hits = self._nav_hits.get(i, 0)
            if fault.times is not None and hits >= fault.times:
                continue
            self._nav_hits[i] = hits + 1
            return fault
        return None

    async def aclose(self) -> None:
        """Close the robot; later ``perform`` calls raise ``BackendUnavailable``."""
        self._closed = True

    async def __aenter__(self) -> SimRobot:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    # ------------------------------------------------------------------ test helpers

    def entries(self, action_id: str) -> list[LogEntry]:
        """Log entries of one action id (usually one)."""
        return [e for e in self.log if e.command.action_id == action_id]

    def outcome(self, action_id: str) -> Outcome | None:
        """The outcome of the latest command with this action id, ``None`` if never received."""
        found = self.entries(action_id)
        return found[-1].outcome if found else None


def expected_navigation_seconds(
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    speed: float,
    turn_rate: float,
) -> float:
    """How long the simulated base takes from ``start`` to ``goal`` (x, y, heading):
    turn towards the goal, drive, turn to the final heading."""
    x0, y0, h0 = start
    x, y, h = goal
    distance = math.hypot(x - x0, y - y0)
    course = math.degrees(math.atan2(y - y0, x - x0)) if distance > 1e-6 else h0
    turns = abs(_wrap(course - h0)) + abs(_wrap(h - course))
    return distance / speed + turns / turn_rate


def _wrap(angle: float) -> float:
    a = math.fmod(angle, 360.0)
    if a <= -180.0:
        a += 360.0
    elif a > 180.0:
        a -= 360.0
    return a


def _lerp3(
    a: tuple[float, float, float], b: tuple[float, float, float], f: float
) -> tuple[float, float, float]:
    return (a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f)


class _Motion:
    """One command's motion on the simulated body, whoever drives it (``perform``'s task
    or a :class:`MotionHandle`'s loop callbacks): the body moved tick by tick, a fault
    or a loss noticed at its tick, the cut on cancel, the log entry kept."""

    __slots__ = (
        "apply",
        "command",
        "entry",
        "fail_at",
        "fault",
        "fraction",
        "hangs",
        "robot",
        "start",
        "total",
    )

    def __init__(
        self, robot: SimRobot, command: Command, entry: LogEntry, fault: Fault | None, now: float
    ) -> None:
        self.robot = robot
        self.command = command
        self.entry = entry
        self.fault = fault
        self.apply = robot._begin(command)
        total = command.duration
        if not total > 0.0:  # max(0.0, duration) without the call (a motion per action)
            total = 0.0
        self.fail_at = None
        self.hangs = False
        if fault is not None:
            kind = fault.kind
            if kind == "slow":
                total *= fault.factor
            elif kind == "fail":
                self.fail_at = fault.at
            elif kind == "hang":
                self.hangs = True
        self.total = total
        self.start = now
        self.fraction = 0.0

    def _failure(self, fraction: float) -> ActuatorFailed:
        assert self.fault is not None
        return ActuatorFailed(self.robot._fail_message(self.command, self.fault, fraction))

    def fail_at_once(self) -> None:
        """A ``fail`` fault at 0 % fails before the first tick."""
        if self.fail_at is not None and self.fail_at <= 0:
            raise self._failure(0.0)

    def delay(self, now: float) -> float:
        """Seconds to the next tick (shortened to the start of a scheduled loss)."""
        robot = self.robot
        step = robot.progress_interval  # min(interval, max(0.0, left)), without the calls
        left = self.total - (now - self.start)
        if left < step:
            step = left if left > 0.0 else 0.0
        return robot._step(step, now) if robot._lost else step

    def tick(self, now: float) -> float:
        """The tick at ``now``: the body moves; returns the fraction done (raises on a
        loss or a ``fail`` fault)."""
        robot = self.robot
        if robot._lost:  # the message is built only when a loss may be on
            robot._check_reachable(f"command {self.command.action_id!r}", now)
        elapsed = now - self.start
        total = self.total
        # _EPSILON: float time never quite reaches ``total`` on a virtual loop
        fraction = 1.0 if elapsed >= total - _EPSILON else elapsed / total
        self.fraction = fraction
        fail_at = self.fail_at
        if fail_at is not None and elapsed >= fail_at * total - _EPSILON:
            self.apply(min(fraction, fail_at, 0.999))
            self.entry.fraction = min(fraction, fail_at)
            raise self._failure(fraction)
        apply = self.apply  # a slot's function called as ``self.apply()`` is a generic lookup
        apply(fraction)
        self.entry.fraction = fraction
        return fraction

    def cancelled(self, now: float) -> None:
        """Stopped where it was cut (a hung command never moved)."""
        if not self.hangs:
            total = self.total
            cut = 1.0 if total <= 0 else min((now - self.start) / total, 0.999)
            if cut > self.fraction:
                self.apply(cut)
                self.entry.fraction = self.fraction = cut
        self.robot._cut(self.command)
        self.entry.outcome, self.entry.ended = "cancelled", now

    def failed(self, exc: BaseException, now: float) -> None:
        self.robot._cut(self.command)
        self.entry.outcome, self.entry.ended, self.entry.error = "failed", now, str(exc)

    def release(self) -> None:
        busy = self.robot._busy
        aid = self.command.action_id
        for res in self.command.resources:
            if busy.get(res) == aid:
                del busy[res]

    def completed(self, now: float) -> None:
        self.entry.outcome, self.entry.ended = "complete", now


class MotionHandle:
    """A command moving under loop callbacks (:meth:`SimRobot.start_motion`).

    It takes the loop hops ``perform`` in a task took: its first step queued at the
    start, then per tick a timer and a queued step; :meth:`cancel` queues the step that
    handles the cancellation (or lets the queued one do it), as cancelling the task
    did. So events land in the trace in the same order, without a task, a future and a
    coroutine resumption per tick.
    """

    __slots__ = (
        "_command",
        "_deadline",
        "_done",
        "_handle",
        "_late",
        "_loop",
        "_motion",
        "_must_cancel",
        "_on_end",
        "_on_progress",
        "_robot",
        "_state",
        "_tick",
        "_virtual",
        "_waiter",
    )

    def __init__(
        self,
        robot: SimRobot,
        command: Command,
        on_progress: ProgressCallback,
        on_end: Callable[[BaseException | None], None],
    ) -> None:
        loop = asyncio.get_running_loop()
        self._loop = loop
        # on a virtual loop a tick's timer is a lazy step: no loop pass when alone at its instant
        self._virtual = loop if isinstance(loop, VirtualEventLoop) else None
        self._robot = robot
        self._command = command
        self._on_progress = on_progress
        self._on_end = on_end
        self._motion: _Motion | None = None
        self._must_cancel = False
        self._done = False
        self._waiter: asyncio.Future[None] | None = None
        # the deadline left unarmed by watch(), or armed late by _begin
        self._deadline: tuple[float, Callable[..., object], tuple[Any, ...]] | None = None
        self._late: asyncio.TimerHandle | None = None
        self._state = "begin"  # begin | timer | step | hang | "" (running its step or done)
        virtual = self._virtual  # a virtual loop schedules this handle again for the ticks
        self._handle: asyncio.Handle | None = (
            loop.call_soon(self._begin) if virtual is None else virtual.call_soon_step(self._begin)
        )

    def done(self) -> bool:
        return self._done

    def waiter(self) -> asyncio.Future[None]:
        """A future done when the motion is (what a join awaits)."""
        if self._waiter is None:
            self._waiter = self._loop.create_future()
            if self._done:
                self._waiter.set_result(None)
        return self._waiter

    def watch(
        self, due: float, callback: Callable[..., object], *args: Any
    ) -> asyncio.TimerHandle | None:
        """``loop.call_at(due, callback, *args)``: the caller's deadline for this motion.

        ``None`` (no timer) when the motion is sure to have ended by then: on a virtual
        loop time moves only between callbacks, so the motion of a robot without faults
        ends on schedule, at its start + its duration, and a later deadline's timer would
        only ever be cancelled (a timer an action). Should a fault added meanwhile meet
        the motion at its first step, the deadline is armed then, until the motion ends.
        """
        virtual = self._virtual
        if (
            virtual is None
            or self._robot.faults
            or not virtual._virtual_now + self._command.duration + _DEADLINE_SLACK < due
        ):
            return self._loop.call_at(due, callback, *args)
        self._deadline = (due, callback, args)
        return None

    def cancel(self) -> None:
        """Stop the motion where it is, in the next step (``on_end(CancelledError())``)."""
        if self._done or self._must_cancel:
            return
        self._must_cancel = True
        handle = self._handle
        if self._state == "timer" and isinstance(handle, LazyStep) and handle.woken():
            return  # the tick's step is queued already: it handles the cancel
        if self._state in ("timer", "hang"):  # the sleep is cancelled: its task woke
            if self._handle is not None:
                self._handle.cancel()
            self._handle = self._loop.call_soon(self._step)
            self._state = "step"

    # ------------------------------------------------------------------ steps

    def _begin(self) -> None:
        running = self._handle  # the handle this step runs from
        self._handle = None
        self._state = ""
        if self._must_cancel:  # cancelled before its first step: perform never ran
            self._finish()
            return
        now = self._loop.time()
        try:
            motion = self._robot._open(self._command, now)
        except Exception as exc:
            self._end(exc)
            return
        self._motion = motion
        deadline = self._deadline
        if deadline is not None and motion.fault is not None:  # a fault after watch()
            self._late = self._loop.call_at(deadline[0], deadline[1], *deadline[2])
        if motion.hangs:
            self._state = "hang"  # only a cancel ends it
            return
        try:
            motion.fail_at_once()
        except ActuatorFailed as exc:
            motion.failed(exc, now)
            motion.release()
            self._end(exc)
            return
        # the ticks' step, bound once (a bound method per tick was a generic lookup and an
        # object); _finish lets go of it
        self._tick: Callable[[], None] = self._step
        self._wait(now, motion.delay(now), running)

    def _wait(self, now: float, delay: float, running: asyncio.Handle | None = None) -> None:
        """Sleep ``delay`` to the next tick (``running``: the handle of the step that ends
        here, scheduled again on a virtual loop)."""
        if delay <= 0.0:  # asyncio.sleep(0) is a bare yield: the step is queued again
            self._handle = self._loop.call_soon(self._tick)
            self._state = "step"
            return
        virtual = self._virtual
        if virtual is not None:
            self._handle = virtual.call_lazy_step_at(now + delay, self._tick, running)
        else:
            self._handle = self._loop.call_later(delay, self._wake)
        self._state = "timer"

    def _wake(self) -> None:
        """The sleep's timer: its task's next step is queued."""
        self._handle = self._loop.call_soon(self._step)
        self._state = "step"

    def _step(self) -> None:
        running = self._handle  # the handle this step runs from
        self._handle = None
        self._state = ""
        motion = self._motion
        assert motion is not None
        virtual = self._virtual
        now = virtual._virtual_now if virtual is not None else self._loop.time()
        if self._must_cancel:
            motion.cancelled(now)
            motion.release()
            self._end(asyncio.CancelledError())
            return
        on_progress = self._on_progress  # (a slot's callable: see _Motion.tick)
        try:
            fraction = motion.tick(now)
            on_progress(fraction)
        except (ActuatorFailed, BackendUnavailable) as exc:
            motion.failed(exc, now)
            motion.release()
            self._end(exc)
            return
        except Exception as exc:  # from on_progress: perform let it through
            motion.release()
            self._end(exc)
            return
        if fraction >= 1.0:
            motion.release()
            motion.completed(now)
            self._end(None)
            return
        self._wait(now, motion.delay(now), running)

    def _end(self, error: BaseException | None) -> None:
        self._done = True  # first: a cancel from on_end comes too late (the task was ending)
        on_end = self._on_end  # (a slot's callable: see _Motion.tick)
        on_end(error)
        self._finish()

    def _finish(self) -> None:
        self._done = True
        # the forest's callbacks hold its run, which holds this handle: let go of them
        # (nothing calls them now), so a motion dies by reference counting, not by gc
        self._on_progress = self._on_end = self._tick = _ended
        self._deadline = None
        if self._late is not None:
            self._late.cancel()
            self._late = None
        waiter = self._waiter
        if waiter is not None and not waiter.done():
            waiter.set_result(None)


def _ended(*_: object) -> None:
    """What a finished :class:`MotionHandle` calls back (nothing: it no longer does)."""


MotionStarter = Callable[..., MotionHandle]
""":meth:`SimRobot.start_motion`'s signature, as the forest holds it."""


def _limbs_apply(
    st: Any, leaves: Any, kind: str, what: str, command: Command
) -> Callable[[float], None]:
    def apply(fraction: float) -> None:
        if fraction < 1.0:
            for leaf in leaves:
                st.partial[leaf] = (what, fraction)
            return
        for leaf in leaves:
            st.partial.pop(leaf, None)
            st.animating.pop(leaf, None)
            if kind == "pose":
                st.poses[leaf] = command.name or st.poses.get(leaf, "neutral")
            elif kind == "point":
                st.poses[leaf] = "point"
                assert command.target is not None
                st.pointing[leaf] = command.target

    return apply


def _face_apply(st: Any, field: str, command: Command) -> Callable[[float], None]:
    def apply(fraction: float) -> None:
        if fraction >= 1.0:
            setattr(st, field, command.name or "neutral")

    return apply


def _look_apply(st: Any, gaze0: Any, target: Any) -> Callable[[float], None]:
    def apply(fraction: float) -> None:
        if fraction >= 1.0:
            st.gaze = target
        elif gaze0 is not None:
            st.gaze = _lerp3(gaze0, target, fraction)
        else:
            st.gaze = gaze0

    return apply


def _turn_apply(st: Any, torso0: float, angle: float) -> Callable[[float], None]:
    def apply(fraction: float) -> None:
        st.torso_deg = torso0 + (angle - torso0) * min(fraction, 1.0)

    return apply


def _no_apply(fraction: float) -> None:
    return None
