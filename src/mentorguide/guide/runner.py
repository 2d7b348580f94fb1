"""Running a whole tour (SPEC §10, §11): the behaviour tree, the robot's pose, navigation,
operator commands and recovery, on one robot and one clock.

:class:`TourRunner` owns one tour run: it builds the tree (:mod:`mentorguide.guide.tree`),
ticks it on the clock, and carries out what the leaves ask for — speak the intro, make
the body safe, drive to a stand, present an exhibit (a fresh controller per scenario,
seeing the room from the robot's current pose), wait for a lost robot, apologise. Operator
commands arrive on an :class:`~mentorguide.operator.OperatorChannel` and are answered
with a :class:`~mentorguide.operator.CommandResult`.

Everything goes into one trace, ``t`` in seconds since the tour start: a header, the tour
events (``tour_start``, ``nav_start``, ``nav_progress``, ``nav_done``, ``nav_fail``,
``exhibit_start``, ``exhibit_done``, ``operator``, ``pause``, ``resume``, ``tour_done``)
and each scenario's events carrying ``"exhibit": ID`` (``intro``/``outro`` for the tour's
own speech), their action ids prefixed by the scenario's number (``3.a12``) so that the
whole trace stays unambiguous.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, cast

import py_trees

from mentorguide.audience.scripted import ShiftedPeople
from mentorguide.backends import conforms, robot_liveness
from mentorguide.clock import LoopClock
from mentorguide.errors import BackendUnavailable, NavigationFailed, RobotLost, ScenarioError
from mentorguide.guide.present import ScenarioChooser
from mentorguide.guide.tree import build_tree, render_tree
from mentorguide.language import Scenario, parse
from mentorguide.operator import CommandResult, OperatorChannel, OperatorCommand
from mentorguide.player.player import Player, PlayResult
from mentorguide.player.session import controller_factory, detect_language
from mentorguide.player.summary import PlaySummary, summarize
from mentorguide.profile import Profile
from mentorguide.protocols import (
    Actuator,
    ChatClient,
    Navigator,
    PeopleSource,
    SpeechEngine,
    SpeechListener,
)
from mentorguide.questions import DEFAULT_TIMEOUT, AnswerContext
from mentorguide.questions.flow import QuestionFlow
from mentorguide.tour import Corpus, Exhibit, RobotPose
from mentorguide.trace import HEADER, Trace, TraceEvent, wall_start

__all__ = [
    "EXHIBIT_OUTCOMES",
    "ExhibitRecord",
    "ExhibitTrace",
    "TourResult",
    "TourRunner",
    "robot_available",
]

EXHIBIT_OUTCOMES: tuple[str, ...] = ("presented", "skipped", "failed", "repeated")
Phase = Literal["start", "intro", "exhibits", "outro", "done"]
_ACTION_ID = re.compile(r"^a\d+$")
_ID_IN_TEXT = re.compile(r"(?<![\w.])(a\d+)\b")
_ID_FIELDS = ("action_id", "by", "waits_for", "parent")

_APOLOGY = {
    "en": (
        "<facial:sad> I am sorry, we cannot get to {title} right now. "
        "<facial:neutral> Let us go on."
    ),
    "ru": "<facial:sad> Извините, сейчас мы не можем подойти к экспонату. <facial:neutral> Идём дальше.",
}
_BACK = {
    "en": "<facial:question> Sorry for the interruption. <facial:neutral> Let us go on.",
    "ru": "<facial:question> Простите за перерыв. <facial:neutral> Идём дальше.",
}


def _wrap(angle: float) -> float:
    return (angle + 180.0) % 360.0 - 180.0


def robot_available(actuator: object) -> bool:
    """Whether the robot answers right now: the sim's ``available``, a Zenoh or ROS
    robot's ``alive`` (its liveliness); a backend without the notion: always."""
    value = getattr(actuator, "available", None)
    if value is None:
        value = getattr(actuator, "alive", True)
    return bool(value() if callable(value) else value)


class ExhibitTrace(Trace):
    """One scenario's view of the tour trace: every event it emits goes into the tour
    trace with ``exhibit`` and with its action ids prefixed, and into its own list (the
    scenario's summary)."""

    def __init__(self, parent: Trace, exhibit: str, number: int) -> None:
        super().__init__(parent._clock)
        self.parent = parent
        self.exhibit = exhibit
        self.number = number
        self.prefix = f"{number}."

    def bind_clock(self, clock: Callable[[], float]) -> None:
        self._clock = clock

    def emit(self, event: str, t: float | None = None, **fields: Any) -> TraceEvent:
        for key in _ID_FIELDS:
            value = fields.get(key)
            if isinstance(value, str) and _ACTION_ID.match(value):
                fields[key] = self.prefix + value
        reason = fields.get("reason")
        if isinstance(reason, str) and "a" in reason:
            fields["reason"] = _ID_IN_TEXT.sub(lambda m: self.prefix + m.group(1), reason)
        if t is None and self._clock is not None:
            t = self._clock()
        record = self.parent.emit(event, t, exhibit=self.exhibit, scenario=self.number, **fields)
        self.events.append(record)
        for sink in self._sinks:
            sink(record)
        return record

    def append(self, record: TraceEvent) -> TraceEvent:
        """A record built by the forest goes the way of :meth:`emit` (ids prefixed)."""
        fields = dict(record)
        t = fields.pop("t")
        event = fields.pop("event")
        return self.emit(event, t, **fields)


@dataclass
class ExhibitRecord:
    """What happened at one exhibit visit (an exhibit presented twice has two)."""

    exhibit: str
    title: str
    index: int
    t_start: float
    outcome: str = "presented"
    reason: str | None = None
    t_end: float | None = None
    source: str | None = None
    nav_attempts: int = 0
    nav_seconds: float = 0.0
    events: list[TraceEvent] = field(default_factory=list)
    first_event: int = 0  # where the visit begins in the tour trace's events

    @property
    def duration(self) -> float:
        return (self.t_end if self.t_end is not None else self.t_start) - self.t_start

    @property
    def summary(self) -> PlaySummary:
        return summarize(self.events)


@dataclass(frozen=True)
class TourResult:
    """The end of a tour: ``reason`` is ``completed``, ``operator`` (stopped),
    ``robot_lost`` or ``error``; one record per exhibit visit."""

    reason: str
    records: list[ExhibitRecord]
    trace: Trace
    duration: float

    @property
    def ok(self) -> bool:
        return self.reason in ("completed", "operator")


class TourRunner:
    """One tour on one robot. ``await TourRunner(...).run()`` → :class:`TourResult`.

    ``exhibits`` selects and orders the exhibits (default: the tour's order);
    ``chooser`` picks each scenario (default: stored, else ``scenario.txt``);
    ``operator`` is the command channel (one is made if not given, see
    :attr:`channel`); ``on_speech`` and ``on_event`` feed a live view.
    """

    def __init__(
        self,
        corpus: Corpus,
        profile: Profile,
        actuator: Actuator,
        *,
        clock: LoopClock,
        trace: Trace,
        speech: SpeechEngine,
        system: str = "multiagent",
        seed: int = 0,
        exhibits: Sequence[str] | None = None,
        chooser: ScenarioChooser | None = None,
        operator: OperatorChannel | None = None,
        on_speech: SpeechListener | None = None,
        lead: float = 0.0,
        words: bool = True,
        tick_period: float = 10.0,
        nav_retries: int = 1,
        recover_timeout: float | None = None,
        backend: str = "sim",
        header: dict[str, Any] | None = None,
        script: Sequence[OperatorCommand] = (),
        losses: Sequence[tuple[float, float]] = (),
        people: PeopleSource | None = None,
        answer_client: ChatClient | None = None,
        answer_timeout: float = DEFAULT_TIMEOUT,
    ) -> None:
        self.corpus = corpus
        self.tour = corpus.tour
        self.profile = profile
        self.actuator = actuator
        self.clock = clock
        self.trace = trace
        self.speech = speech
        self.system = system
        self.seed = seed
        ids = list(exhibits) if exhibits is not None else list(self.tour.exhibit_ids)
        for exhibit_id in ids:
            if self.tour.exhibit(exhibit_id) is None:
                raise ScenarioError(
                    f"tour '{self.tour.name}': no exhibit '{exhibit_id}'; it has "
                    f"{', '.join(self.tour.exhibit_ids)} (check --exhibits)"
                )
        self.order = ids
        self.chooser = chooser or ScenarioChooser(corpus, profile)
        self.channel = operator or OperatorChannel()
        self.on_speech = on_speech
        self.lead = lead
        self.words = words
        self.tick_period = tick_period
        self.nav_retries = nav_retries
        self.recover_timeout = (
            self.tour.recover_timeout if recover_timeout is None else recover_timeout
        )
        self.backend = backend
        self.header = header
        self.script = list(script)
        self.losses = list(losses)
        self.people = people
        self.answer_client = answer_client
        self.answer_timeout = answer_timeout
        self._questions: QuestionFlow | None = None
        self.liveness = robot_liveness(actuator)
        nav = (
            cast(Navigator, actuator)
            if conforms(actuator, Navigator) and getattr(actuator, "can_navigate", True)
            else None
        )
        self.navigator: Navigator | None = nav
        # state
        self.pose: RobotPose = self.tour.start_pose
        self.phase: Phase = "start"
        self.cursor = 0
        self.current: ExhibitRecord | None = None
        self.records: list[ExhibitRecord] = []
        self.jump: tuple[str, int | None] | None = None
        self.paused = False  # held between steps
        self.nav_paused = False
        self.stopped = False
        self.lost = False
        self.lost_for_good = False
        self.failure: str | None = None
        self.body_safe = True
        self.player: Player | None = None
        self.nav_task: asyncio.Task[tuple[float, float, float]] | None = None
        self.current_leaf = ""
        self.nav_fraction: float | None = None
        self.root: py_trees.behaviour.Behaviour = build_tree(self)
        self._wake = asyncio.Event()
        self._unpaused = asyncio.Event()
        self._unpaused.set()
        self._jump_taken = asyncio.Event()
        self._tasks: set[asyncio.Task[Any]] = set()
        self._cut: set[asyncio.Task[Any]] = set()
        self._parts = 0
        self._t0 = 0.0
        self._speaking: tuple[str, str, str] = ("", "en", "")

    # ------------------------------------------------------------------ the run

    def show_tree(self, *, status: bool = False) -> str:
        return render_tree(self.root, status=status)

    async def run(self) -> TourResult:
        """Run the tour to its end (or to robot_lost) and return what happened."""
        trace = self.trace
        trace.bind_clock(self.clock.now)
        self._t0 = self.clock.now()
        if self.header is not None:  # the first record, without ``t`` (SPEC §7)
            fields = {k: v for k, v in self.header.items() if k not in ("t", "event")}
            if fields.get("clock") == "real" and "started" not in fields:
                fields.update(wall_start(self.clock.wall_origin()))  # exports align video
            trace.set_header({"event": HEADER, **fields})
        trace.emit(
            "tour_start",
            t=self._t0,
            tour=self.tour.name,
            exhibits=list(self.order),
            pose=self.pose.as_list(),
        )
        consumer = asyncio.get_running_loop().create_task(self._consume())
        self._apply_losses()
        for command in self.script:
            self.spawn(self._scripted(command))
        reason = "error"
        try:
            while True:
                self._wake.clear()
                self.root.tick_once()
                if self.root.status in (
                    py_trees.common.Status.SUCCESS,
                    py_trees.common.Status.FAILURE,
                ):
                    break
                with contextlib.suppress(TimeoutError):
                    async with asyncio.timeout(self.tick_period):
                        await self._wake.wait()
            if self.lost_for_good or (self.lost and not robot_available(self.actuator)):
                reason = "robot_lost"  # (also: lost in the outro, and still gone)
            elif self.stopped:
                reason = "operator"
            else:
                reason = "completed"
        except asyncio.CancelledError:
            reason = "interrupted"
            raise
        finally:
            self.phase = "done"
            self._jump_taken.set()
            self.root.stop(py_trees.common.Status.INVALID)
            for task in list(self._tasks):
                if not task.cancelling():  # once: a leaf the tree cut is unwinding
                    task.cancel()
            for task in list(self._tasks):
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
            self.channel.close()
            consumer.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await consumer
            if reason != "robot_lost":
                with contextlib.suppress(Exception):
                    await self.safe_state()
            if self.current is not None:  # cut short (SIGTERM, Ctrl-C): it ends in the trace
                self._close_record("failed", reason)
            trace.emit("tour_done", reason=reason, pose=self.pose.as_list())
        return TourResult(reason, self.records, trace, self.clock.now() - self._t0)

    def _apply_losses(self) -> None:
        lose = getattr(self.actuator, "lose", None)
        if not self.losses:
            return
        if not callable(lose):
            raise ScenarioError(
                f"--fault robot-lost needs the simulated robot (backend '{self.backend}' "
                "cannot be made to disappear from here)"
            )
        for at, seconds in self.losses:
            lose(self.clock.to_loop_time(self._t0 + at), seconds)

    async def _scripted(self, command: OperatorCommand) -> None:
        """A scripted command, submitted at its tour time (``at``)."""
        await self.clock.sleep_until(self._t0 + (command.at or 0.0))
        await self.channel.submit(command)

    def spawn(self, coro: Any) -> asyncio.Task[Any]:
        """Start a leaf's work; its end wakes the tick loop."""
        task: asyncio.Task[Any] = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)

        def done(t: asyncio.Task[Any]) -> None:
            self._tasks.discard(t)
            self._wake.set()

        task.add_done_callback(done)
        return task

    def cut(self, task: asyncio.Task[Any]) -> None:
        """A leaf's task was cancelled by the tree (a jump): it is still unwinding."""
        self._cut.add(task)

    def unwinding(self) -> bool:
        """Whether a cancelled leaf has not finished yet: the trace must record its end
        (a cut move's ``nav_fail``) before the visit ends and the next one starts."""
        self._cut = {t for t in self._cut if not t.done()}
        return bool(self._cut)

    def held(self, for_jump: bool = True) -> bool:
        """Whether a new step must wait: the tour is paused, or a jump is pending."""
        return self.paused or (for_jump and self.jump is not None)

    def has_part(self, part: str) -> bool:
        speech = getattr(self.tour, part, None)
        return speech is not None and bool(speech.text and speech.text.strip())

    @property
    def exhibit(self) -> Exhibit:
        found = self.tour.exhibit(self.order[self.cursor])
        assert found is not None
        return found

    def tour_time(self) -> float:
        now: float = self.clock.now()
        return now - self._t0

    def status_line(self) -> str:
        """Where the tour is, for the live view."""
        if self.phase == "exhibits" and self.cursor < len(self.order):
            where = f"exhibit {self.cursor + 1}/{len(self.order)} {self.order[self.cursor]}"
        else:
            where = self.phase
        state = (
            " · paused"
            if self.paused or self.nav_paused or (self.player is not None and self.player.paused)
            else ""
        )
        leaf = self.current_leaf
        if self.nav_fraction is not None and self.phase == "exhibits":
            leaf = f"navigating {self.nav_fraction:.0%}"
        return f"tour: {where} · {leaf}{state}"

    # ------------------------------------------------------------------ exhibit bookkeeping

    def begin_exhibits(self) -> None:
        self.phase = "exhibits"

    def note_exhibit_started(self) -> None:
        if self.current is not None or self.cursor >= len(self.order):
            return
        ex = self.exhibit
        self.lost = False
        self.failure = None
        self.current = ExhibitRecord(ex.id, ex.title, self.cursor, self.tour_time())
        self.current.first_event = len(self.trace.events)
        self.trace.emit(
            "exhibit_start",
            exhibit=ex.id,
            title=ex.title,
            index=self.cursor,
            pose=self.pose.as_list(),
        )

    def _close_record(self, outcome: str, reason: str | None) -> None:
        record = self.current
        if record is None:
            return
        record.outcome, record.reason, record.t_end = outcome, reason, self.tour_time()
        # by position, not by time: the trace rounds t, so the visit's first instant
        # could fall before an unrounded t_start (--fast lost the first tags)
        record.events = [
            e for e in self.trace.events[record.first_event :] if e.get("exhibit") == record.exhibit
        ]
        self.trace.emit(
            "exhibit_done",
            exhibit=record.exhibit,
            outcome=outcome,
            reason=reason,
            source=record.source,
            duration=round(record.duration, 6),
        )
        self.records.append(record)
        self.current = None

    def finish_exhibit(self, *, presented_ok: bool) -> bool:
        """The exhibit's pass ended; ``True`` while exhibits are left."""
        self.note_exhibit_started()  # a pass that ended within its first tick
        if presented_ok and self.failure is None:
            self._close_record("presented", None)
        elif self.failure == "robot_lost":
            self._close_record("failed", "robot_lost")
        else:
            self._close_record("skipped", self.failure or "failed")
        self.cursor += 1
        self._wake.set()  # the next exhibit starts in this instant, not at the next tick
        return self.cursor < len(self.order) and not self.lost_for_good

    def take_jump(self) -> bool:
        """Apply the pending operator jump; ``True`` when the exhibits are over."""
        assert self.jump is not None
        verb, target = self.jump
        self.jump = None
        started = self.current is not None
        begun = started or bool(self.records)
        if started:
            outcome = "repeated" if verb == "repeat" else "skipped"
            self._close_record(
                outcome,
                f"operator {verb}" + (f" {self.order[target]}" if target is not None else ""),
            )
        if verb == "skip" and begun:
            self.cursor += 1
        elif verb == "repeat" and not started:
            self.cursor = max(0, self.cursor - 1)
        elif verb == "goto" and target is not None:
            self.cursor = target
        self._jump_taken.set()
        self._wake.set()
        if verb == "stop":
            self.stopped = True
            return True
        return self.cursor >= len(self.order)

    # ------------------------------------------------------------------ leaves' work

    async def _play(
        self, scenario: Scenario, exhibit: str, language: str | None, at: Exhibit | None
    ) -> PlayResult | None:
        self._parts += 1
        sub = ExhibitTrace(self.trace, exhibit, self._parts)
        view = self.tour.seen_from(self.pose, at)
        extra: dict[str, Any] = {}
        if self.people is not None:  # the audience's clock counts from the tour start
            extra["people"] = ShiftedPeople(self.people, self._t0)
        controller = controller_factory(self.system)(
            self.profile,
            self.actuator,
            clock=self.clock,
            trace=sub,
            tour=view,
            seed=self.seed + self._parts,
            **extra,
        )
        player = Player(
            controller,
            self.speech,
            clock=self.clock,
            trace=sub,
            lead=self.lead,
            on_speech=self.on_speech,
            restart_clock=False,
            words=self.words,
            robot=self.liveness,  # SPEC §12: a lost robot stops speech, done robot_lost
        )
        self.player = player
        self._questions = None
        self._speaking = (exhibit, language or detect_language(scenario.text), scenario.text)
        self.body_safe = False
        try:
            result: PlayResult | None = await player.play(
                scenario, language=language or detect_language(scenario.text)
            )
        except RobotLost:  # the player recorded done robot_lost; the tree recovers
            self.lost = True
            self.body_safe = False  # the safe-pose moves could not reach the robot
            return None
        except asyncio.CancelledError:
            # the player preempted and sent every agent to its safe state before its
            # `done`: no second, unrecorded stop on the way out
            self.body_safe = any(
                e["event"] == "done" and e.get("reason") != "robot_lost" for e in sub.events
            )
            raise
        finally:
            self.player = None
            self._questions = None
        self.body_safe = True  # the player's stop (or preempt) sent every limb to its safe pose
        return result

    async def speak_part(self, part: str) -> None:
        self.phase = "intro" if part == "intro" else "outro"
        speech = getattr(self.tour, part)
        assert speech is not None and speech.text is not None
        scenario = parse(speech.text, self.profile, self.tour)
        await self._play(scenario, part, speech.language, None)

    async def safe_state(self) -> None:
        """Every agent to its safe state (the player leaves it so; after an error the
        forest is halted once more)."""
        if self.body_safe or not robot_available(self.actuator):
            return
        controller = controller_factory(self.system)(
            self.profile,
            self.actuator,
            clock=self.clock,
            trace=Trace(self.clock.now),
            tour=self.tour,
        )
        await controller.stop()
        self.body_safe = True

    async def navigate(self) -> bool:
        """Drive to the current exhibit's stand; False on failure (reason in ``failure``)."""
        ex = self.exhibit
        goal = ex.stand_pose
        record = self.current
        if goal is None or self.navigator is None:
            return True  # presents from where the robot is
        if (
            self.pose.distance_to(goal) < 0.01
            and abs(_wrap(self.pose.heading - goal.heading)) < 1.0
        ):
            return True  # already there
        if record is not None:
            record.nav_attempts += 1
        attempt = record.nav_attempts if record is not None else 1
        start = self.pose
        t0 = self.tour_time()
        self.trace.emit(
            "nav_start",
            exhibit=ex.id,
            attempt=attempt,
            start=start.as_list(),
            goal=goal.as_list(),
            distance=round(start.distance_to(goal), 6),
        )
        quarter = [0]

        def progress(fraction: float) -> None:
            self.nav_fraction = fraction
            step = math.floor(fraction * 4 + 1e-9)
            if 0 < step < 4 and step > quarter[0]:
                quarter[0] = step
                self.trace.emit("nav_progress", exhibit=ex.id, progress=round(fraction, 3))

        navigator = self.navigator
        while True:
            try:
                await self._unpaused.wait()  # a move halted by a pause drives on at resume
            except asyncio.CancelledError:
                self._nav_fail(ex, attempt, t0, "cancelled", by=self._cut_by())
                raise
            if self.jump is not None:  # cut while halted: the move ends here
                self._nav_fail(ex, attempt, t0, "cancelled", by=self.jump[0])
                return False
            task = asyncio.get_running_loop().create_task(
                navigator.navigate(
                    goal.x,
                    goal.y,
                    goal.heading,
                    progress,
                    speed=self.tour.base_speed,
                    turn_rate=self.tour.base_turn_rate,
                )
            )
            self.nav_task = task
            try:
                x, y, heading = await task
            except asyncio.CancelledError:
                current = asyncio.current_task()
                cut = current is not None and current.cancelling() > 0
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task  # the backend halts the base and reads its pose back
                self._pose_from_navigator()
                if not cut and self.nav_paused:
                    continue  # paused: the base halted; drive on after resume
                # the move ends in the trace too (skip, goto, stop, SIGTERM): not a failure
                self._nav_fail(ex, attempt, t0, "cancelled", by=self._cut_by())
                if cut:
                    raise
                return False  # a jump cut the move: the exhibit loop moves on
            except NavigationFailed as exc:
                if exc.pose is not None:
                    self.pose = RobotPose(x=exc.pose[0], y=exc.pose[1], heading=exc.pose[2])
                self.failure = f"navigation failed: {exc}"
                self._nav_fail(ex, attempt, t0, str(exc))
                return False
            except BackendUnavailable as exc:
                self.lost = True
                self.failure = "robot_lost"
                self._nav_fail(ex, attempt, t0, f"robot_lost: {exc}")
                return False
            finally:
                self.nav_task = None
                self.nav_fraction = None
            self.pose = RobotPose(x=x, y=y, heading=heading)
            self.failure = None  # a retry that got there
            seconds = self.tour_time() - t0
            if record is not None:
                record.nav_seconds += seconds
            self.trace.emit(
                "nav_done",
                exhibit=ex.id,
                attempt=attempt,
                pose=self.pose.as_list(),
                duration=round(seconds, 6),
            )
            return True

    def _cut_by(self) -> str:
        """What cut a move: the operator's jump verb, else the run's end (SIGTERM)."""
        return self.jump[0] if self.jump is not None else "interrupted"

    def _nav_fail(
        self, ex: Exhibit, attempt: int, t0: float, reason: str, *, by: str | None = None
    ) -> None:
        seconds = self.tour_time() - t0
        if self.current is not None:
            self.current.nav_seconds += seconds
        extra: dict[str, Any] = {"by": by} if by is not None else {}
        self.trace.emit(
            "nav_fail",
            exhibit=ex.id,
            attempt=attempt,
            pose=self.pose.as_list(),
            duration=round(seconds, 6),
            reason=reason,
            **extra,
        )

    def _pose_from_navigator(self) -> None:
        """Where a halted move left the base: a remote backend's read-back ``base_pose``
        (Zenoh: the robot's reported state; ROS: the last ``move_base`` feedback), the
        simulated robot's own state."""
        base = getattr(self.navigator, "base_pose", None)
        if base is None:
            base = getattr(getattr(self.navigator, "state", None), "base", None)
        if isinstance(base, tuple) and len(base) == 3:
            self.pose = RobotPose(x=base[0], y=base[1], heading=base[2])

    async def present(self) -> bool:
        ex = self.exhibit
        if not robot_available(self.actuator):
            self.lost, self.failure = True, "robot_lost"
            return False
        chosen = await self.chooser.choose(ex.id)
        if self.current is not None:
            self.current.source = chosen.source
        await self._play(chosen.scenario, ex.id, ex.language, ex)
        if self.lost:
            self.failure = "robot_lost"
            self.body_safe = False  # the safe-pose moves could not reach the robot
            return False
        return True

    async def wait_for_robot(self) -> bool:
        if not self.lost:
            return True
        if self.liveness is not None:  # the backend tells when its robot is back
            if await self.liveness.wait_alive(self.recover_timeout):
                return True
            self.lost_for_good = True
            return False
        deadline = self.clock.now() + self.recover_timeout
        while self.clock.now() < deadline - 1e-9:
            if robot_available(self.actuator):
                return True
            await self.clock.sleep(min(0.25, max(0.0, deadline - self.clock.now())))
        if robot_available(self.actuator):
            return True
        self.lost_for_good = True
        return False

    async def apologise(self) -> None:
        ex = self.exhibit
        lang = ex.language if ex.language in _APOLOGY else "en"
        text = (_BACK if self.lost else _APOLOGY)[lang].format(title=ex.title or ex.id)
        scenario = parse(text, self.profile, self.tour)
        await self._play(scenario, ex.id, lang, ex)

    # ------------------------------------------------------------------ operator

    async def _consume(self) -> None:
        async for pending in self.channel:
            command = pending.command
            try:
                result, then = self.decide(command)
            except Exception as exc:  # a command must never break the tour
                result, then = CommandResult("not_applicable", f"{type(exc).__name__}: {exc}"), None
            self.trace.emit(
                "operator",
                **command.trace_fields(),
                result=result.code,
                message=result.message or None,
            )
            if then is not None:
                await then
            pending.reply(result)

    async def handle(self, command: OperatorCommand) -> CommandResult:
        """Carry out one command now (without the channel); a refusal is a result."""
        result, then = self.decide(command)
        if then is not None:
            await then
        return result

    def decide(self, command: OperatorCommand) -> tuple[CommandResult, Any]:
        """The result of ``command`` in the tour's state, and the work it still needs
        (a coroutine to await: a jump preempts and waits for the tree to move on)."""
        verb = command.verb
        if self.phase == "done":
            return CommandResult("no_tour", "the tour has ended"), None
        if verb == "pause":
            return self._pause(), None
        if verb == "resume":
            return self._resume(), None
        if verb in ("skip", "repeat", "goto"):
            if self.phase == "outro" or (self.phase != "exhibits" and verb == "repeat"):
                return (
                    CommandResult(
                        "not_applicable",
                        f"{verb} applies to an exhibit; the tour is at its {self.phase}",
                    ),
                    None,
                )
            target: int | None = None
            if verb == "goto":
                if command.exhibit not in self.order:
                    return (
                        CommandResult(
                            "unknown_exhibit",
                            f"no exhibit '{command.exhibit}' in this tour; it has {', '.join(self.order)}",
                        ),
                        None,
                    )
                target = self.order.index(command.exhibit)
            return CommandResult.accepted(f"{command.render()}: preempting"), self._jump(
                verb, target
            )
        if verb == "question":
            return self._question(command), None
        if verb == "stop":
            if self.phase == "outro":
                self.stopped = True
                return CommandResult.accepted("the outro is cut short"), self._preempt_player()
            return CommandResult.accepted("the tour ends with its outro"), self._jump("stop", None)
        return CommandResult(
            "not_applicable", f"'{verb}' is not handled by the tour runner here"
        ), None

    def _question(self, command: OperatorCommand) -> CommandResult:
        """A listener's question: answered at the end of the current sentence while a
        scenario plays (SPEC §11, :mod:`mentorguide.questions.flow`)."""
        player = self.player
        if player is None or not player.playing:
            return CommandResult(
                "not_applicable", "questions are answered while the robot speaks at an exhibit"
            )
        if self._questions is None or self._questions.player is not player:
            self._questions = QuestionFlow(
                player,
                self._answer_context,
                clock=self.clock,
                trace=player.trace,
                client=self._answer_llm(),
                timeout=self.answer_timeout,
            )
        result = self._questions.can_answer()
        if result.ok:
            self.spawn(self._questions.ask(command))
        return result

    def _answer_llm(self) -> ChatClient | None:
        if self.answer_client is not None:
            return self.answer_client
        return self.chooser.client if self.chooser.llm == "openai" else None

    def _answer_context(self, said: str) -> AnswerContext:
        exhibit, language, text = self._speaking
        entry = next((e for e in self.corpus.exhibits if e.id == exhibit), None)
        found = self.tour.exhibit(exhibit)
        return AnswerContext(
            description=entry.description if entry is not None and entry.description else text,
            profile=self.profile,
            tour=self.tour,
            exhibit_id=exhibit if found is not None else (self.order[0] if self.order else exhibit),
            exhibit_title=found.title if found is not None else "",
            narrative=said,
            language=language,
            location=self.tour.name,
        )

    async def _preempt_player(self) -> None:
        if self.player is not None:
            await self.player.preempt()

    def _pause(self) -> CommandResult:
        if self.paused or self.nav_paused or (self.player is not None and self.player.paused):
            return CommandResult("already_paused", "the tour is already paused")
        player = self.player
        if player is not None:
            result = player.pause()
            if result.code != "not_applicable":
                return result
        if self.nav_task is not None and not self.nav_task.done():
            self.nav_paused = True
            self._unpaused.clear()
            self.nav_task.cancel()
            self.trace.emit("pause", during="navigation", exhibit=self.order[self.cursor])
            return CommandResult.accepted("the base halts")
        self.paused = True
        self._unpaused.clear()
        self.trace.emit("pause", during="between")
        return CommandResult.accepted("the tour holds before its next step")

    def _resume(self) -> CommandResult:
        player = self.player
        if player is not None and player.paused:
            return player.resume()
        if self.nav_paused or self.paused:
            during = "navigation" if self.nav_paused else "between"
            self.nav_paused = self.paused = False
            self._unpaused.set()
            self.trace.emit("resume", during=during)
            self._wake.set()
            return CommandResult.accepted("the tour goes on")
        return CommandResult("not_paused", "the tour is not paused")

    async def _jump(self, verb: str, target: int | None) -> None:
        """Preempt what runs now, then let the exhibit loop move the cursor."""
        self.paused = self.nav_paused = False
        self._unpaused.set()
        self._jump_taken = asyncio.Event()
        self.jump = (verb, target)
        player = self.player
        if player is not None:
            await player.preempt()
        # a move under way is cut by the tree (its leaf cancelled once, at the next tick):
        # a second cancel would cut the backend's halt handshake short
        self._wake.set()
        await self._jump_taken.wait()
