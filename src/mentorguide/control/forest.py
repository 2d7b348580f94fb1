"""The agent forest: agents built from a profile, the policy applied, actions executed.

:class:`AgentForest` owns one :class:`~mentorguide.control.agent.Agent` per profile agent
(the exhibit agent is an :class:`~mentorguide.control.android.AndroidAgent`), an index of
running and pending actions *by resource*, and one asyncio task per executing action.
Every request goes through the forest's conflict policy
(:func:`~mentorguide.control.policy.resolve`, Algorithm 1, unless another
:class:`~mentorguide.control.policy.Policy` such as the baseline's
:func:`~mentorguide.control.policy.interrupt` is given); the forest only carries the
decision out and writes the trace (SPEC §7). An actuator call has one deadline,
``duration × timeout_factor + timeout_margin`` from the profile's ``[control]``: a
failing or silent actuator fails that one action, nothing else (the simulated robot's
motions in virtual time arm it only when they could outlast it: ``MotionHandle.watch``).
"""

from __future__ import annotations

import asyncio
import weakref
from collections import deque
from collections.abc import Callable, Sequence
from functools import partial
from typing import TYPE_CHECKING, Any, Literal, Protocol, TypeVar

from mentorguide.control.agent import _COMPLETE, Agent, Outcome, Run, new_run
from mentorguide.control.android import AndroidAgent, ExhibitPlan
from mentorguide.control.commands import CommandBuilder, action_agent, action_tag
from mentorguide.control.policy import Policy, Request, resolve
from mentorguide.errors import ActuatorFailed, ScenarioError
from mentorguide.language import parse_action
from mentorguide.language.actions import (
    Action,
    Anim,
    Exh,
    Look,
    Point,
    Pose,
    Turn,
)
from mentorguide.profile.model import Profile
from mentorguide.protocols import Actuator, Ask, Clock, Command, PeopleSource
from mentorguide.tour import Tour
from mentorguide.trace import Trace, TraceEvent, round3, round6

if TYPE_CHECKING:
    from mentorguide.backends.sim import MotionHandle

__all__ = ["AgentForest", "ForestListener", "SameInstant"]

SameInstant = Literal["together", "sequential"]
"""How requests of one clock instant are decided (SPEC §4 rule 6): ``together``, highest
priority first, or ``sequential``, one by one in arrival order (the paper's)."""

_PREPARED_CACHE = 4096
"""How many distinct (action, agent) checks the forest remembers at least (the oldest
first out; a profile with a larger catalogue gets room for it twice)."""


_NO_RESOURCES: frozenset[str] = frozenset()

_T = TypeVar("_T")
_DERIVED: dict[tuple[int, Callable[[Profile], Any]], tuple[weakref.ref[Profile], Any]] = {}


def profile_derived(profile: Profile, build: Callable[[Profile], _T]) -> _T:
    """``build(profile)``, worked out once per profile object and kept while it lives: a
    profile is immutable, and a forest (a dispatcher) is built per play."""
    key = (id(profile), build)
    known = _DERIVED.get(key)
    if known is not None and known[0]() is profile:
        value: _T = known[1]
        return value
    value = build(profile)

    def forget(ref: weakref.ref[Profile]) -> None:
        if _DERIVED.get(key, (None,))[0] is ref:
            del _DERIVED[key]

    _DERIVED[key] = (weakref.ref(profile, forget), value)
    return value


class _Shape:
    """What a forest reads of its profile's agent tree, per agent (see :func:`profile_derived`)."""

    __slots__ = (
        "agent_map",
        "ancestors",
        "prepared_max",
        "requests",
        "resource_tuples",
        "resources",
        "scope",
        "sorted_resources",
        "tag_priority",
        "tag_values",
    )

    def __init__(self, profile: Profile) -> None:
        self.ancestors = {a: frozenset(anc) for a, anc in profile.ancestors.items()}
        self.scope = {
            a: frozenset((a, *profile.ancestors[a], *profile.descendants[a]))
            for a in profile.agent_map
        }
        self.resources = profile.subtree_resources
        self.sorted_resources = {a: sorted(r) for a, r in self.resources.items()}
        # what a command names as its resources (a run's sorted resources as a tuple)
        self.resource_tuples = {a: tuple(r) for a, r in self.sorted_resources.items()}
        catalogue = sum(len(a.poses) + len(a.animations) for a in profile.agents)
        self.prepared_max = max(_PREPARED_CACHE, 2 * catalogue)
        # the policy's view of a leaf's request, by (agent, priority, source, from_parent):
        # derived from the agent tree and those four alone, filled in as forests ask
        self.requests: dict[tuple[str, int, str, bool], Request] = {}
        # read per prepared action (a read off a pydantic model is not specialized)
        self.agent_map = profile.agent_map
        self.tag_priority = {t: spec.priority for t, spec in profile.tags.items()}
        self.tag_values = {t: spec.values for t, spec in profile.tags.items()}


def _safe_waves(profile: Profile) -> tuple[tuple[Action, ...], ...]:
    """The agents' safe actions in waves (see :meth:`AgentForest.halt`; parsed at the first
    halt, then kept: see :func:`profile_derived`)."""
    waves: list[tuple[set[str], list[Action]]] = []
    for spec in profile.agents:
        text = spec.safe_action
        if text is None:
            continue
        action = parse_action(text, profile)
        held = set(profile.subtree_resources[action_agent(action, profile)])
        later = [i for i, (used, _) in enumerate(waves) if used & held]
        index = later[-1] + 1 if later else 0
        if index == len(waves):
            waves.append((set(), []))
        waves[index][0].update(held)
        waves[index][1].append(action)
    return tuple(tuple(actions) for _, actions in waves)


_PROGRESS_STEP = 0.25
"""The trace records an action's progress at the first report at or after each quarter."""

_OUTCOME_EVENT: dict[Outcome, str] = {o: o.value for o in Outcome}
"""Each outcome's event name (an enum's ``.value`` is a slow descriptor, read per end)."""


class _Prepared:
    """What a request of one action object needs every time: its tag text, agent, the
    reason it cannot run (``None``: it can), its type and its tag's priority."""

    __slots__ = ("action", "kind", "name", "priority", "problem", "tag")

    def __init__(
        self, action: Action, kind: str, tag: str, name: str, problem: str | None, priority: int
    ) -> None:
        self.action = action  # held: the key is its id, which stays unique while held
        self.tag = tag
        self.name = name
        self.problem = problem
        self.kind = kind
        self.priority = priority


class ForestListener(Protocol):
    """Observes the forest (the default/background scheduler is one)."""

    def on_start(self, run: Run) -> None: ...

    def on_end(self, run: Run, outcome: str) -> None: ...


class AgentForest:
    """The agents of one robot and the actions running on them.

    ``request`` decides synchronously and returns the new action's id (``a1``, ``a2``, …,
    so traces are deterministic); execution happens in tasks on the running loop.

    ``policy`` decides every request (default :func:`~mentorguide.control.policy.resolve`).
    ``uniform_priority``, for a system without priorities (the baseline): every request
    runs at that one priority, whatever its tag, source or override, and the trace
    leaves ``priority`` out. ``people`` is the live audience (SPEC §11) that eye contact
    and the audience targets follow.

    ``same_instant`` (default: the profile's ``[control] same_instant``) says how
    :meth:`request_many` decides a batch of requests of one instant.
    """

    def __init__(
        self,
        profile: Profile,
        actuator: Actuator,
        *,
        clock: Clock,
        trace: Trace,
        tour: Tour | None = None,
        seed: int = 0,
        policy: Policy = resolve,
        uniform_priority: int | None = None,
        same_instant: SameInstant | None = None,
        people: PeopleSource | None = None,
    ) -> None:
        self.profile = profile
        self.policy = policy
        self.uniform_priority = uniform_priority
        self.actuator = actuator
        self.clock = clock
        self.trace = trace
        self.tour = tour if tour is not None else Tour()
        self.builder = CommandBuilder(profile, self.tour, seed=seed, people=people, now=clock.now)
        control = profile.control
        self.threshold = control.delay_threshold
        self.same_instant: SameInstant = same_instant or control.same_instant
        self.timeout_factor = control.timeout_factor
        self.timeout_margin = control.timeout_margin
        self.priorities = profile.priorities
        exh_agent = profile.tags["exh"].agent if "exh" in profile.tags else None
        self.agents: dict[str, Agent] = {}
        for spec in profile.agents:
            agent: Agent
            if spec.name == exh_agent:
                agent = AndroidAgent(spec, profile, self.tour)
                agent.audience_centre = self.builder.audience_centre
            else:
                agent = Agent(spec, profile)
            agent.setup()
            self.agents[spec.name] = agent
        # the agent tree's tables as one attribute: past 30 attributes a CPython 3.11
        # instance keeps its attributes in a dict of its own, and every self.method()
        # call is then looked up unspecialized (~500 instructions more; a test keeps it)
        self._shape = profile_derived(profile, _Shape)
        self.holders: dict[str, list[Run]] = {r: [] for r in profile.resources}
        self.alive: dict[str, Run] = {}
        self.listeners: list[ForestListener] = []
        self._count = 0
        self._tasks: set[asyncio.Task[None]] = set()
        # the simulated robot's callback motions (no task per action), when it offers them
        self._start_motion = getattr(actuator, "callback_motion", None)
        self._motions: set[MotionHandle] = set()
        self._queue: deque[Run] = deque()
        self._draining = False
        self._waiters: list[asyncio.Future[None]] = []
        # by the action object's id (and the agent asked for, if any): hashing a pydantic
        # model costs more than the check; an id alone is no tuple kept or made per request;
        # a dict, as an OrderedDict's calls are not specialized (~600 instructions more)
        self._prepared: dict[int | tuple[int, str], _Prepared] = {}
        pr = self.priorities
        self._source_priority = {
            "default": pr.default,
            "background": pr.background,
            "stop": pr.safety,
        }
        self._durations: dict[int, tuple[Action, str, float]] = {}  # by the action's id

    # ------------------------------------------------------------------ public

    def request(
        self,
        action: Action,
        *,
        source: str = "scenario",
        priority: int | None = None,
        offset: int | None = None,
        planned_t: float | None = None,
        from_parent: bool = False,
        parent: str | None = None,
        agent: str | None = None,
        duration: float | None = None,
    ) -> str:
        """Decide one action now (SPEC §4) and return its id; see the trace for the rest."""
        now = self.clock.now()  # _request's body here: a frame less on every request
        run = self._open(
            action, source, priority, offset, planned_t, from_parent, parent, agent, duration, now
        )
        if not run.ended:
            self._handle(run, now)
        if self._queue:
            self._drain()
        return run.action_id

    def request_many(self, asks: Sequence[Ask]) -> list[str]:
        """Decide requests of one clock instant (SPEC §4 rule 6) and return their ids.

        Every request is recorded first, in the given (scenario) order. ``together``: they
        are then decided highest priority first, ties in that order, and a request lost
        to a higher-priority winner of this instant (one that would have pre-empted it
        at once) is ignored with reason ``same_instant`` and the winner in ``by``, rather
        than started and cancelled in zero time. ``sequential``: one by one, as
        :meth:`request` would.
        """
        now = self.clock.now()  # one instant: every request and decision shares it
        runs: list[Run] = []
        for ask in asks:
            run = self._open(
                ask.action, ask.source, ask.priority, ask.offset, ask.planned_t,
                False, None, None, None, now,
            )  # fmt: skip
            runs.append(run)
        if self.same_instant == "sequential" or len(runs) < 2:
            for run in runs:
                if not run.ended:
                    self._handle(run, now)
                    self._drain()
            return [run.action_id for run in runs]
        order = sorted(range(len(runs)), key=lambda i: (-runs[i].priority, i))
        winners: dict[str, int] = {}
        for i in order:
            run = runs[i]
            if run.ended:
                continue
            if run.plan is not None and isinstance(run.action, Exh):
                self._plan_exhibit(run, run.action)  # the arms as the winners left them
            self._handle(run, now, winners=winners)
            if not run.ended:
                winners[run.action_id] = run.priority
            self._drain()
        return [run.action_id for run in runs]

    def set_stopped(self, stopped: bool) -> None:
        for a in self.agents.values():
            a.stopped = stopped

    def cancel_all(self, by: str) -> None:
        """Cancel every running and pending action, naming ``by`` as the cause."""
        now = self.clock.now()  # one decision, one time: every cancel shares it
        for run in list(self.alive.values()):
            if run.parent is None:
                self._cancel(run, by, now)
        for run in list(self.alive.values()):
            self._cancel(run, by, now)
        self._drain()

    async def halt(self, by: str) -> None:
        """Stop every agent, cancel everything (naming ``by``), then send each agent with
        a safe state there (source ``stop``) and wait for the moves (SPEC §5).

        Safe states that share a resource (the face, then its brows and eyes) go in
        waves, in profile order, each wave once the one before has ended, so that none
        pre-empts or blocks another."""
        self.set_stopped(True)
        self.cancel_all(by)
        await self.join()
        for wave in profile_derived(self.profile, _safe_waves):
            for action in wave:
                self.request(action, source="stop")
            await self.wait_until(lambda: not self.alive)
        await self.join()

    def busy(self, resources: frozenset[str], above: int | None = None) -> bool:
        """Whether an action (of priority > ``above``, if given) holds one of ``resources``."""
        for r in resources:
            for e in self.holders.get(r, ()):
                if above is None or e.priority > above:
                    return True
        return False

    async def wait_until(self, condition: Callable[[], bool]) -> None:
        """Wait (on forest events, not on time) until ``condition()`` holds."""
        loop = asyncio.get_running_loop()
        while not condition():
            fut: asyncio.Future[None] = loop.create_future()
            self._waiters.append(fut)
            try:
                await fut
            finally:
                if fut in self._waiters:
                    self._waiters.remove(fut)

    async def join(self, timeout: float | None = None) -> bool:
        """Wait until every actuator task has returned (after a cancel, a stop).

        ``timeout`` (default: the profile's ``timeout_margin``, at least 1 s) bounds the
        wait for a backend that does not honour cancellation; returns whether all
        tasks returned in time (their actions have already ended in the trace).
        """
        limit = timeout if timeout is not None else max(1.0, self.timeout_margin)
        try:
            async with asyncio.timeout(limit):
                # Wait on the tasks still running only: since CPython 3.12 gather() over
                # finished tasks returns without yielding, so the done-callbacks that
                # empty ``_tasks`` would never run and a `while self._tasks` would spin.
                while pending := self._pending():
                    await asyncio.gather(*pending, return_exceptions=True)
        except TimeoutError:
            return False
        return True

    def _pending(self) -> list[asyncio.Future[None]]:
        """What a join waits for: the actuator tasks and the motions still running."""
        pending: list[asyncio.Future[None]] = [task for task in self._tasks if not task.done()]
        if self._motions:
            self._motions = {m for m in self._motions if not m.done()}
            pending += [m.waiter() for m in self._motions]
        return pending

    # ------------------------------------------------------------------ requests

    def _request(
        self,
        action: Action,
        source: str,
        priority: int | None,
        offset: int | None,
        planned_t: float | None,
        from_parent: bool,
        parent: str | None,
        agent: str | None,
        duration: float | None,
        now: float | None = None,
    ) -> Run:
        if now is None:
            now = self.clock.now()
        run = self._open(
            action, source, priority, offset, planned_t, from_parent, parent, agent, duration, now
        )
        if not run.ended:
            self._handle(run, now)
        return run

    def _open(
        self,
        action: Action,
        source: str,
        priority: int | None,
        offset: int | None,
        planned_t: float | None,
        from_parent: bool,
        parent: str | None,
        agent: str | None,
        duration: float | None,
        now: float,
    ) -> Run:
        """Build and record a request (``ignore`` at once when it cannot run at all)."""
        self._count += 1
        aid = f"a{self._count}"
        key = id(action) if agent is None else (id(action), agent)
        prepared = self._prepared.get(key)
        if prepared is None or prepared.action is not action:
            prepared = self._prepare(action, agent)
            self._prepared[key] = prepared
            if len(self._prepared) > self._shape.prepared_max:
                del self._prepared[next(iter(self._prepared))]  # the oldest
        tag, name, problem = prepared.tag, prepared.name, prepared.problem
        if self.uniform_priority is not None:
            priority = self.uniform_priority
        elif priority is None:
            priority = self._source_priority.get(source, prepared.priority)
        resources = self._shape.resources.get(name, _NO_RESOURCES)
        run = new_run(
            aid,
            name,
            priority,
            resources,
            source,
            parent,
            action,
            tag,
            self._shape.sorted_resources.get(name, []),
            duration,  # override_duration
            from_parent,
        )
        if problem is None and prepared.kind == "exh":
            self._plan_exhibit(run, action)  # type: ignore[arg-type]  # the request names the resources it will hold
        record = self._record("request", run, now)
        if offset is not None:
            record["offset"] = offset
        if planned_t is not None:
            record["planned_t"] = planned_t
        self.trace.append(record)
        if problem is not None:
            self._emit("ignore", run, now, reason=f"invalid: {problem}")
            run.ended = True
            return run
        return run

    def _plan_exhibit(self, run: Run, action: Exh) -> ExhibitPlan:
        android = self.agents[run.agent]
        assert isinstance(android, AndroidAgent)
        arms = {
            arm: self._shape.resources[arm]
            for arm in self.profile.tags["exh"].pointing_arms.values()
        }
        plan = android.plan(action, run.priority, self.holders, arms)
        resources: set[str] = set()
        for part_agent in plan.agents:
            resources |= self._shape.resources[part_agent]
        run.resources = frozenset(resources)
        run.trace_resources = sorted(resources)
        run.common = None  # its records name these resources
        run.plan = plan
        return plan

    def _handle(
        self, run: Run, now: float | None = None, *, winners: dict[str, int] | None = None
    ) -> None:
        """Decide ``run`` and carry the decision out; ``winners`` are the requests of
        this instant decided before it (id → priority), for rule 6."""
        if now is None:
            now = self.clock.now()
        agent = self.agents[run.agent]
        key = (run.agent, run.priority, run.source, run.from_parent)
        request = self._shape.requests.get(key) if run.plan is None else None
        if request is None:
            request = Request(
                run.agent,
                run.priority,
                run.trace_resources,
                run.source,
                self._shape.scope[run.agent],
                self._shape.ancestors[run.agent],
                run.from_parent,
            )
            if run.plan is None:  # a composite's resources depend on its plan
                self._shape.requests[key] = request
        d = self.policy(
            request,
            self.holders,
            now=now,
            stopped=agent.stopped,
            pending=agent.pending,
            threshold=self.threshold,
        )
        if d.supersedes is not None:  # at most one delayed action per agent
            old = d.supersedes
            assert isinstance(old, Run)
            self._unpark(old)
            old.ended = True
            self._emit("ignore", old, now, reason="superseded", by=run.action_id)
            self._ended(old, "ignore")
        if d.kind == "ignore":
            winner = self._instant_winner(d.reason, run.priority, winners) if winners else None
            if winner is not None:
                self._emit(
                    "ignore", run, now, reason="same_instant", rule="same_instant", by=winner
                )
            else:
                self._emit("ignore", run, now, reason=d.reason, rule=d.rule)
            self._ended(run, "ignore")
        elif d.kind == "delay":
            assert d.waits_for is not None
            waits_for = d.waits_for
            assert isinstance(waits_for, Run)
            run.waits_for = waits_for
            waits_for.waiting.append(run)
            agent.pending = run
            self._hold(run)
            self._emit("delay", run, now, waits_for=waits_for.action_id, rule=d.rule)
        else:
            # SPEC §7, causal: each victim's cancel is written before the start that
            # pre-empts it, at the same time (read once for the whole decision)
            for victim in d.cancel:
                assert isinstance(victim, Run)
                self._cancel(victim, run.action_id, now)
            self._start(run, now)

    def _instant_winner(
        self, reason: str | None, priority: int, winners: dict[str, int]
    ) -> str | None:
        """The winner of this instant (a composite for its part) that made a request of
        ``priority`` lose, when it outranks it (it would have pre-empted it at once)."""
        aid = reason
        while aid is not None:
            if aid in winners:
                return aid if winners[aid] > priority else None
            holder = self.alive.get(aid)
            aid = holder.parent if holder is not None else None
        return None

    # ------------------------------------------------------------------ execution

    def _start(self, run: Run, now: float) -> None:
        action = run.action
        assert action is not None
        run.started = now
        agent = self.agents[run.agent]
        plan = run.plan
        if plan is not None:
            if plan.delegated:  # traced only when the mirror arm really takes over
                self._emit(
                    "delegate",
                    run,
                    now,
                    delegate=plan.arm,
                    reason=f"{plan.preferred} busy with {plan.busy_with}; {plan.arm} is free",
                )
            run.duration = self._plan_duration(plan)
            self._hold(run)
            self._emit("start", run, now, duration=round(run.duration, 6))
            agent.begin(run)
            self._notify_start(run)
            for part_agent, part_action in plan.parts:
                part = self._request(
                    part_action,
                    run.source,
                    run.priority,
                    None,
                    None,
                    True,
                    run.action_id,
                    part_agent,
                    None,
                    now,
                )
                if part.started is not None and not part.ended:
                    run.parts.append(part)
                    run.open_parts += 1
            if run.open_parts == 0 and not run.ended:
                self._finish(run, Outcome.COMPLETE, now=now)
            return
        if run.override_duration is not None:
            run.duration = run.override_duration
        else:
            # the catalog's, remembered per action object; a turn's follows the heading
            key = id(action)
            known = self._durations.get(key)
            if known is not None and known[0] is action and known[1] == run.agent:
                run.duration = known[2]
            else:
                run.duration = self.builder.duration(action, run.agent)
                if action.type != "turn":
                    if len(self._durations) >= self._shape.prepared_max:
                        self._durations.clear()
                    self._durations[key] = (action, run.agent, run.duration)
        command = self.builder.build(
            run.action_id,
            action,
            agent=run.agent,
            duration=run.duration,
            resources=self._shape.resource_tuples.get(run.agent) or tuple(run.trace_resources),
        )
        run.command = command
        self._hold(run)
        record = self._record("start", run, now)
        record["duration"] = round6(run.duration)
        if command.kind in _CHOSEN_KINDS or command.person is not None:
            _add_chosen(record, command)
        self.trace.append(record)
        agent.begin(run)
        for listener in self.listeners:
            listener.on_start(run)
        loop = asyncio.get_running_loop()
        start_motion = self._start_motion
        if start_motion is not None:
            # partials, not lambdas: a progress report (every tick) is one frame, not two;
            # bound per start, not kept on the forest (that would be a reference cycle,
            # and a play's objects would wait for the collector instead of going at its end)
            motion = start_motion(
                command, partial(self._progress, run), partial(self._performed, run)
            )
            run.task = motion
            if len(self._motions) >= 64:
                self._motions = {m for m in self._motions if not m.done()}
            self._motions.add(motion)
        else:
            task = loop.create_task(self._perform(run))
            run.task = task
            self._tasks.add(task)
            task.add_done_callback(self._tasks.discard)
        # One timer per action: at the deadline the task is cancelled (a timeout), and
        # only then is the backstop armed, for a backend that swallows the cancellation.
        deadline = run.duration * self.timeout_factor + self.timeout_margin
        due = loop.time() + deadline
        if start_motion is not None:  # no timer when the motion is sure to end before
            run.deadline = motion.watch(due, self._deadline_passed, run, deadline)
        else:
            run.deadline = loop.call_at(due, self._deadline_passed, run, deadline)

    def _plan_duration(self, plan: ExhibitPlan) -> float:
        longest = 0.0
        for part_agent, part_action in plan.parts:
            longest = max(longest, self.builder.duration(part_action, part_agent))
        return longest

    async def _perform(self, run: Run) -> None:
        command = run.command
        assert command is not None
        try:
            await self.actuator.perform(command, partial(self._progress, run))
        except asyncio.CancelledError as exc:
            timeout = run.timed_out and not run.ended  # our deadline cancelled it
            if timeout:
                task = asyncio.current_task()
                if task is not None:
                    task.uncancel()
            outside = not timeout and not run.ended  # cancelled outside (loop shutdown)
            self._performed(run, exc)
            if outside:
                raise
            return
        except Exception as exc:  # a broken backend fails its action, not the forest
            self._performed(run, exc)
            return
        self._performed(run, None)

    def _performed(self, run: Run, error: BaseException | None) -> None:
        """The actuator call of ``run`` ended (``None``: completed): the action ends so.

        Shared by the task around ``perform`` and the simulated robot's callback motion.
        """
        if error is None:
            self._finish(run, _COMPLETE)
        elif isinstance(error, asyncio.CancelledError):
            if run.ended:  # the forest cancelled it: already traced
                return
            if not run.timed_out:
                self._finish(run, Outcome.FAIL, reason="cancelled outside the forest")
                return
            deadline = run.duration * self.timeout_factor + self.timeout_margin
            self._finish(
                run,
                Outcome.FAIL,
                reason=f"timeout: the actuator did not answer within {deadline:.2f} s",
            )
        elif isinstance(error, ActuatorFailed):
            self._finish(run, Outcome.FAIL, reason=f"actuator failed: {error}")
        else:
            self._finish(
                run, Outcome.FAIL, reason=f"actuator error: {type(error).__name__}: {error}"
            )
        if self._queue:  # what the end let go of (most ends: nothing)
            self._drain()

    def _deadline_passed(self, run: Run, deadline: float) -> None:
        if run.ended or run.task is None:
            return
        run.timed_out = True
        run.task.cancel()
        run.deadline = asyncio.get_running_loop().call_later(
            max(0.1, self.timeout_margin), self._backstop, run, deadline
        )

    def _backstop(self, run: Run, deadline: float) -> None:
        if run.ended:
            return
        self._finish(
            run,
            Outcome.FAIL,
            reason=f"timeout: the actuator did not answer within {deadline:.2f} s "
            "and ignored the cancellation",
        )
        if run.task is not None:
            run.task.cancel()
        self._drain()

    def _progress(self, run: Run, fraction: float) -> None:
        if run.ended or fraction < run.next_mark:
            return
        mark = run.next_mark
        while mark <= fraction and mark < 1.0:
            mark += _PROGRESS_STEP
        run.next_mark = mark
        progress = round3(1.0 if fraction > 1.0 else fraction)  # min(fraction, 1.0), no call
        record = self._record("progress", run, None)  # no _emit: no keyword dict per tick
        record["progress"] = progress
        self.trace.append(record)

    def _finish(
        self, run: Run, outcome: Outcome, reason: str | None = None, now: float | None = None
    ) -> None:
        if run.ended:
            return
        if now is None:
            now = self.clock.now()
        run.ended = True  # first, so that ending parts does not end the composite again
        if run.deadline is not None:
            run.deadline.cancel()
        self._release(run)
        event = _OUTCOME_EVENT[outcome]
        record = self._record(event, run, now)
        if reason is not None:
            record["reason"] = reason
        self.trace.append(record)
        for part in run.parts:
            if not part.ended:
                self._finish(
                    part, outcome, reason=f"composite {run.action_id} ended: {reason}", now=now
                )
        self.agents[run.agent].end(run, outcome)
        self._after_end(run, event, now)

    def _cancel(self, run: Run, by: str, now: float | None = None) -> None:
        if run.ended:
            return
        if now is None:
            now = self.clock.now()
        if run.started is None:  # pending: it never started, so no end()
            self._unpark(run)
            run.ended = True
            self._emit("cancel", run, now, by=by)
            self._ended(run, "cancel")
            return
        run.ended = True  # first, so that cancelling parts does not finish the composite
        if run.deadline is not None:
            run.deadline.cancel()
        self._release(run)
        self._emit("cancel", run, now, by=by)
        for part in run.parts:  # a cancel runs down the composite's parts
            self._cancel(part, by, now)
        self.agents[run.agent].end(run, Outcome.CANCEL)
        if run.task is not None:
            run.task.cancel()
        self._after_end(run, "cancel", now)

    def _after_end(self, run: Run, outcome: str, now: float | None = None) -> None:
        """Bookkeeping shared by every end of a started action."""
        if run.waiting:
            self._queue.extend(run.waiting)
            run.waiting.clear()
        parent = self.alive.get(run.parent) if run.parent is not None else None
        if parent is not None and not parent.ended:
            parent.open_parts -= 1
            if outcome == "fail":
                parent.part_failed = True
            if parent.open_parts <= 0:
                self._finish(
                    parent,
                    Outcome.FAIL if parent.part_failed else Outcome.COMPLETE,
                    reason="a part failed" if parent.part_failed else None,
                    now=now,
                )
        self._ended(run, outcome)

    def _ended(self, run: Run, outcome: str) -> None:
        self.alive.pop(run.action_id, None)
        for listener in self.listeners:
            listener.on_end(run, outcome)
        if self._waiters:
            waiters, self._waiters = self._waiters, []
            for fut in waiters:
                if not fut.done():
                    fut.set_result(None)

    def _notify_start(self, run: Run) -> None:
        for listener in self.listeners:
            listener.on_start(run)

    def _drain(self) -> None:
        """Handle again the delayed actions whose blocker ended (outside any decision)."""
        if self._draining:
            return
        self._draining = True
        try:
            while self._queue:
                run = self._queue.popleft()
                if run.ended:
                    continue
                self._unpark(run)
                if run.plan is not None and isinstance(run.action, Exh):
                    # a delayed exh chooses its arm again: the arms may have changed
                    self._plan_exhibit(run, run.action)
                self._handle(run)
        finally:
            self._draining = False

    # ------------------------------------------------------------------ index

    def _hold(self, run: Run) -> None:
        self.alive[run.action_id] = run
        for r in run.trace_resources:
            self.holders[r].append(run)

    def _release(self, run: Run) -> None:
        for r in run.resources:
            lst = self.holders[r]
            if run in lst:
                lst.remove(run)

    def _unpark(self, run: Run) -> None:
        """Take a pending action out of the index and of its agent's pending slot."""
        self._release(run)
        agent = self.agents[run.agent]
        if agent.pending is run:
            agent.pending = None
        if run.waits_for is not None:
            waiting = run.waits_for.waiting
            if run in waiting:
                waiting.remove(run)
            run.waits_for = None

    # ------------------------------------------------------------------ helpers

    def _emit(self, event: str, run: Run, t: float | None = None, **extra: Any) -> None:
        record = self._record(event, run, t)
        for key, value in extra.items():
            if value is not None:
                record[key] = value
        self.trace.append(record)

    def _record(self, event: str, run: Run, t: float | None) -> TraceEvent:
        """An event's common fields in the trace's key order (the hot path of every
        decision), a copy of the run's own; the caller adds its own and appends it."""
        common = run.common
        if common is None:
            common = run.common = self._common(run)
        record = common.copy()
        record["t"] = self.clock.now() if t is None else t
        record["event"] = event
        return record

    def _common(self, run: Run) -> TraceEvent:
        """The fields every record of ``run`` starts with (``t`` and ``event`` left to fill)."""
        # made once a run (each record copies it): the keys in the trace's order
        common: TraceEvent = {
            "t": 0.0,
            "event": "",
            "agent": run.agent,
            "action_id": run.action_id,
            "action": run.tag,
        }
        if self.uniform_priority is None:  # a system without priorities records none
            common["priority"] = run.priority
        common["resources"] = run.trace_resources
        common["source"] = run.source
        if run.parent is not None:
            common["parent"] = run.parent
        return common

    def _tag_priority(self, kind: str) -> int:
        """A tag type's priority (``kind``: an action's type, its discriminator)."""
        priority = self._shape.tag_priority.get("exh" if kind == "point" else kind)
        return priority if priority is not None else self.priorities.none

    def _prepare(self, action: Action, agent: str | None) -> _Prepared:
        """Tag text, agent and the reason it cannot run (``None``: it can), for ``action``."""
        tag = action_tag(action)
        # the discriminator read once (a read off a pydantic model is not specialized;
        # an isinstance on one is an ABC check)
        kind = action.type
        priority = self._tag_priority(kind)
        try:
            name = agent if agent is not None else action_agent(action, self.profile)
            self._check(action, kind, name, tag)
        except ScenarioError as exc:
            return _Prepared(action, kind, tag, agent or "", str(exc), priority)
        return _Prepared(action, kind, tag, name, None, priority)

    def _check(self, action: Action, kind: str, agent: str, tag: str) -> None:
        """Raise :class:`ScenarioError` when ``action`` (of type ``kind``, tag text ``tag``)
        cannot run on ``agent``."""
        where = f"<{tag}> on agent '{agent}'"
        spec = self._shape.agent_map.get(agent)
        if spec is None:
            raise ScenarioError(f"{where}: no such agent in profile {self.profile.source}")
        if kind == "pause":
            raise ScenarioError(f"{where}: a pause is speech, not an action")
        if kind == "pose":
            pose: Pose = action  # type: ignore[assignment]
            if pose.name not in spec.poses:
                raise ScenarioError(f"{where}: no pose '{pose.name}'; it has {list(spec.poses)}")
        elif kind == "anim":
            anim: Anim = action  # type: ignore[assignment]
            if anim.name not in spec.animations:
                raise ScenarioError(
                    f"{where}: no animation '{anim.name}'; it has {list(spec.animations)}"
                )
        elif kind in _VALUE_KINDS:
            values = self._shape.tag_values[kind]
            value = action.params()[0]
            if values and value not in values:
                raise ScenarioError(f"{where}: '{value}' is not one of {list(values)}")
        elif kind == "look":
            look: Look = action  # type: ignore[assignment]
            self._check_target(where, look.target, numbers=look.point is not None)
        elif kind == "point":
            point: Point = action  # type: ignore[assignment]
            self._check_target(where, point.target, numbers=False)
        elif kind == "turn":
            turn: Turn = action  # type: ignore[assignment]
            self._check_target(where, turn.target, numbers=turn.angle is not None)
        elif kind == "exh":
            exh: Exh = action  # type: ignore[assignment]
            if not isinstance(self.agents[agent], AndroidAgent):
                raise ScenarioError(f"{where}: only the exhibit agent runs exh composites")
            self._check_target(where, exh.exhibit, numbers=False)

    def _check_target(self, where: str, target: str, *, numbers: bool) -> None:
        if numbers or target in ("audience", "listener"):
            return
        if self.tour.exhibit(target) is None:
            raise ScenarioError(
                f"{where}: the tour '{self.tour.name}' has no exhibit '{target}' "
                f"(it has {list(self.tour.exhibit_ids)})"
            )


_VALUE_KINDS = frozenset({"facial", "brows", "eyes"})
"""The tag types whose one parameter is one of the profile's values (when it lists them)."""

_CHOSEN_KINDS = frozenset({"look", "point", "turn"})
"""The command kinds whose start records a target chosen at run time."""


def _add_chosen(record: TraceEvent, command: Command) -> None:
    """What a start records of the targets chosen at run time (SPEC §7): ``target`` for a
    look or point, ``heading`` for a turn, ``person`` when a person is looked at."""
    kind = command.kind
    if kind == "look" or kind == "point":
        if command.target is not None:
            x, y, z = command.target  # a point: no comprehension (a frame) per look
            record["target"] = [round6(x), round6(y), round6(z)]
    elif kind == "turn" and command.angle_deg is not None:
        record["heading"] = round6(command.angle_deg)
    if command.person is not None:
        record["person"] = command.person
