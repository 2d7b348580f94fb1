"""The seams of mentorguide: small protocols, each with who calls it and when.

Everything that touches the outside world (time, actuators, speech, LLMs) goes through
one of these, so the same control code drives the in-process simulated robot, a robot
over Zenoh or ROS, and a virtual-time experiment.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

if TYPE_CHECKING:
    from mentorguide.errors import RobotLost
    from mentorguide.language.actions import Action

__all__ = [
    "Actuator",
    "Ask",
    "BatchController",
    "ChatClient",
    "ChatMessage",
    "Clock",
    "Command",
    "Controller",
    "Navigator",
    "PeopleSource",
    "Person",
    "ProgressCallback",
    "RobotLiveness",
    "Source",
    "SpeechEngine",
    "SpeechEvent",
    "SpeechListener",
    "SpeechMark",
    "Utterance",
]

Source = Literal["scenario", "default", "background", "stop"]
"""Who asked for an action: a scenario tag, a default behaviour, a background action, or
the safe-pose move on stop."""


@runtime_checkable
class Clock(Protocol):
    """Time for control code. Called by agents, the player and backends whenever they wait.

    ``now()`` is seconds since the scenario clock started. Implementations:
    :class:`mentorguide.clock.RealClock` and :class:`mentorguide.clock.VirtualClock`.
    """

    def now(self) -> float: ...

    async def sleep(self, seconds: float) -> None: ...

    async def sleep_until(self, t: float) -> None: ...


# --------------------------------------------------------------------------- actuators


@dataclass(frozen=True, slots=True)
class Command:
    """One physical command for a backend, fully resolved by the control layer.

    ``kind`` is one of ``pose, anim, facial, brows, eyes, look, turn, point``. Targets are
    resolved to numbers before a backend sees them (a listener or an exhibit becomes a
    position in the room frame, ``audience`` becomes an angle), so a backend needs no
    tour knowledge. ``duration`` is the expected execution time in seconds.
    """

    action_id: str
    agent: str
    kind: str
    name: str | None = None
    times: int = 1
    target: tuple[float, float, float] | None = None
    angle_deg: float | None = None
    duration: float = 0.0
    resources: tuple[str, ...] = ()
    person: str | int | None = None
    """Who the target is, when it is a person: a tracked id, or the index of a tour
    listener (the trace records it; backends may ignore it)."""


ProgressCallback = Callable[[float], None]
"""Called by a backend with the fraction done (0..1) while a command executes."""


@runtime_checkable
class Actuator(Protocol):
    """A robot body. Called by the agent forest, one call per action it starts.

    ``perform`` returns when the command has completed, raises
    :class:`~mentorguide.errors.ActuatorFailed` when the robot reports failure, and is
    cancelled (``asyncio.CancelledError``) to cancel the command: an implementation must
    stop the motion (and tell a remote robot) before re-raising. The forest wraps every
    call in a deadline derived from ``command.duration``.
    """

    async def perform(self, command: Command, on_progress: ProgressCallback) -> None: ...

    async def aclose(self) -> None: ...


@runtime_checkable
class Navigator(Protocol):
    """The robot's base (SPEC §10): outside the agent forest, called by the tour between
    exhibits, after every agent is in its safe state and while no scenario plays.

    ``navigate`` drives to ``(x, y)`` in the room frame and turns to ``heading_deg``,
    reporting the fraction done; it returns the pose reached (x, y, heading), raises
    :class:`~mentorguide.errors.NavigationFailed` when the robot gives up (with the pose
    where it stopped) and :class:`~mentorguide.errors.BackendUnavailable` when the robot
    is gone; cancelling it halts the base. ``speed`` (m/s) and ``turn_rate`` (deg/s) are
    the tour's speeds, which a simulated base follows and a real planner may ignore.
    A remote backend keeps the pose it read back after a move that did not arrive in
    ``base_pose`` (the tour computes its next bearings from it).
    """

    async def navigate(
        self,
        x: float,
        y: float,
        heading_deg: float,
        on_progress: ProgressCallback,
        *,
        speed: float | None = None,
        turn_rate: float | None = None,
    ) -> tuple[float, float, float]: ...


@runtime_checkable
class RobotLiveness(Protocol):
    """A backend that knows whether its robot is there (Zenoh: the robot's liveliness
    token; the simulated robot: :meth:`~mentorguide.backends.sim.SimRobot.lose`).

    The player races :meth:`wait_lost` against each scenario: when it returns, speech
    stops, the run is preempted, ``done`` is recorded with reason ``robot_lost`` and the
    returned :class:`~mentorguide.errors.RobotLost` is raised. A tour then calls
    :meth:`wait_alive` to wait (bounded) for the robot to come back (SPEC §10).
    Get one with :func:`mentorguide.backends.robot_liveness` (None: the backend cannot
    tell).
    """

    @property
    def alive(self) -> bool: ...

    async def wait_lost(self) -> RobotLost:
        """Return (at once if it already is) when the robot is gone; the error says how."""
        ...

    async def wait_alive(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for the robot to be there; whether it is."""
        ...


# --------------------------------------------------------------------------- audience


@dataclass(frozen=True, slots=True)
class Person:
    """One tracked listener: the tracker's ``id``, the ``head`` position in the room frame
    (metres) and whether the person is ``engaged`` (looking at, listening to the robot)."""

    id: str
    head: tuple[float, float, float]
    engaged: bool = True


@runtime_checkable
class PeopleSource(Protocol):
    """The live audience. Called by the command builder each time it resolves a target
    that depends on the listeners (eye contact, ``look:listener``, ``look:audience``,
    ``turn:audience``, the exhibit composite's halfway heading), with the run clock's
    time ``t``.

    ``people(t)`` returns who is tracked at ``t``; an empty sequence means nobody, and
    the tour's fixed listener positions are used instead. It must not block: sources fed
    by middleware return what they last received. Implementations:
    :class:`mentorguide.audience.ScriptedPeople` (a file), ``ZenohPeople``, ``RosPeople``.
    """

    def people(self, t: float) -> Sequence[Person]: ...


# --------------------------------------------------------------------------- control


@runtime_checkable
class Controller(Protocol):
    """What the scenario player drives: the multi-agent forest or the baseline system.

    The player calls ``activate`` at speech start, ``request`` at each tag's speech time,
    ``settle`` after speech end, then ``stop``; ``preempt`` aborts everything at once.
    """

    def activate(self) -> None: ...

    def request(
        self,
        action: Action,
        *,
        source: Source = "scenario",
        offset: int | None = None,
        planned_t: float | None = None,
    ) -> str: ...

    async def settle(self) -> None: ...

    async def stop(self) -> None: ...

    async def preempt(self) -> None: ...


@dataclass(frozen=True, slots=True)
class Ask:
    """One request of a same-instant batch (SPEC §4 rule 6): what ``request`` takes."""

    action: Action
    source: Source = "scenario"
    priority: int | None = None
    offset: int | None = None
    planned_t: float | None = None


@runtime_checkable
class BatchController(Controller, Protocol):
    """A controller that decides the requests of one instant together.

    The player sends the tags of one instant (with only white space or punctuation
    between them) in one ``request_many`` call, in scenario order, when the controller
    has it; otherwise one ``request`` each.
    """

    def request_many(self, asks: Sequence[Ask]) -> list[str]: ...


# --------------------------------------------------------------------------- speech


@dataclass(frozen=True, slots=True)
class SpeechMark:
    """A named point in the spoken text: the tag at character ``offset`` fires here."""

    name: str
    offset: int


@dataclass(frozen=True, slots=True)
class Utterance:
    """What to say: spoken text (tags removed), marks, and pauses (offset, seconds)."""

    text: str
    language: str = "en"
    marks: tuple[SpeechMark, ...] = ()
    pauses: tuple[tuple[int, float], ...] = ()


@dataclass(frozen=True, slots=True)
class SpeechEvent:
    """Reported by a speech engine while it speaks. ``t`` is clock time (seconds)."""

    kind: Literal["start", "mark", "word", "end"]
    t: float
    name: str | None = None
    offset: int | None = None
    length: int | None = None


SpeechListener = Callable[[SpeechEvent], None]


@runtime_checkable
class SpeechEngine(Protocol):
    """Speaks an utterance. Called by the player once per scenario.

    ``speak`` reports ``start``, each ``mark`` when its position is reached, ``word``
    events where the engine knows them, and ``end``; it returns after ``end``.
    Cancelling the task stops speech at once.
    """

    async def speak(self, utterance: Utterance, listener: SpeechListener) -> None: ...


# --------------------------------------------------------------------------- LLM


@dataclass(frozen=True, slots=True)
class ChatMessage:
    role: Literal["system", "user", "assistant"]
    content: str


@runtime_checkable
class ChatClient(Protocol):
    """A chat-completions LLM. Called by the generation pipeline, once per stage/round."""

    async def complete(
        self, messages: Sequence[ChatMessage], *, temperature: float = ...
    ) -> str: ...
