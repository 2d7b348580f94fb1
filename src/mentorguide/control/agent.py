"""Agents: plain classes with a tiny lifecycle, one per profile agent.

Only the forest calls an agent's lifecycle methods, in this order: :meth:`Agent.setup`
once when the forest is built, then for every action that starts on the agent
:meth:`Agent.begin` and, exactly once, :meth:`Agent.end` with its :class:`Outcome`
(whether it completed, was cancelled or failed). An agent subclass can observe or
extend behaviour there; the conflict policy itself lives in
:mod:`mentorguide.control.policy`, and a new robot is a new profile, not a subclass.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol

from mentorguide.control.policy import Entry
from mentorguide.profile.model import AgentSpec, Profile

if TYPE_CHECKING:
    from mentorguide.control.android import ExhibitPlan
    from mentorguide.language.actions import Action
    from mentorguide.protocols import Command
    from mentorguide.trace import TraceEvent

__all__ = ["Agent", "Execution", "Outcome", "Run"]


class Execution(Protocol):
    """An action executing on the actuator: an ``asyncio.Task`` around ``perform``, or
    a callback-driven motion (:class:`mentorguide.backends.sim.MotionHandle`)."""

    def cancel(self) -> object: ...

    def done(self) -> bool: ...


class Outcome(StrEnum):
    """How an action ended, in the trace's words."""

    COMPLETE = "complete"
    """The actuator reported completion."""
    CANCEL = "cancel"
    """Pre-empted by a higher-priority action, or by stop/preempt."""
    FAIL = "fail"
    """The actuator failed or did not answer before the deadline."""


_COMPLETE = Outcome.COMPLETE
"""For the hot paths: a member read off its enum class costs ~900 instructions in CPython
3.11, a module constant ~10."""


@dataclass(slots=True, eq=False)
class Run(Entry):
    """One requested action inside the forest: the policy's :class:`Entry` plus what the
    forest needs to execute and trace it."""

    action: Action | None = None
    tag: str = ""
    trace_resources: list[str] = field(default_factory=list)
    override_duration: float | None = None
    from_parent: bool = False
    command: Command | None = None
    task: Execution | None = None  # cancelled to cancel the action
    deadline: asyncio.TimerHandle | None = None  # the one timer of its deadline
    timed_out: bool = False
    plan: ExhibitPlan | None = None
    parts: list[Run] = field(default_factory=list)
    open_parts: int = 0
    part_failed: bool = False
    waiting: list[Run] = field(default_factory=list)
    waits_for: Run | None = None
    next_mark: float = 0.25
    ended: bool = False
    common: TraceEvent | None = None
    """Its records' common fields (``t`` and ``event`` to fill in), made at its first
    record: each record is a copy (a dict copied costs less than one built key by key)."""


_new_run = object.__new__


def new_run(
    action_id: str,
    agent: str,
    priority: int,
    resources: frozenset[str],
    source: str,
    parent: str | None,
    action: Action | None,
    tag: str,
    trace_resources: list[str],
    override_duration: float | None,
    from_parent: bool,
) -> Run:
    """``Run(...)`` of a new request (not started, duration 0, the other fields their
    defaults), its slots set here: the dataclass ``__init__`` of 24 fields costs three
    times as much, once per request (a test checks both make the same run)."""
    run: Run = _new_run(Run)
    run.action_id = action_id
    run.agent = agent
    run.priority = priority
    run.resources = resources
    run.source = source
    run.duration = 0.0
    run.started = None
    run.parent = parent
    run.action = action
    run.tag = tag
    run.trace_resources = trace_resources
    run.override_duration = override_duration
    run.from_parent = from_parent
    run.command = None
    run.task = None
    run.deadline = None
    run.timed_out = False
    run.plan = None
    run.parts = []
    run.open_parts = 0
    run.part_failed = False
    run.waiting = []
    run.waits_for = None
    run.next_mark = 0.25
    run.ended = False
    run.common = None
    return run


class Agent:
    """One agent of the forest: its spec, whether it is stopped, its pending action.

    ``placed`` is the tag of the last action that completed on this agent while nothing
    has moved its resources since (a default "already in place" is not re-sent).
    """

    def __init__(self, spec: AgentSpec, profile: Profile) -> None:
        self.spec = spec
        self.name = spec.name
        self.profile = profile
        self.stopped = True
        self.pending: Run | None = None
        self.running: dict[str, Run] = {}
        self.placed: str | None = None

    def setup(self) -> None:
        """Called once when the forest is built (connect hardware, read calibration)."""

    def begin(self, run: Run) -> None:
        """Called when ``run`` starts executing on this agent."""
        self.running[run.action_id] = run
        self.placed = None

    def end(self, run: Run, outcome: Outcome) -> None:
        """Called exactly once for every action that began, however it ended."""
        self.running.pop(run.action_id, None)
        if outcome is _COMPLETE and run.parent is None:
            self.placed = run.tag

    def __repr__(self) -> str:
        state = "stopped" if self.stopped else "active"
        return f"<{type(self).__name__} {self.name} {state} running={list(self.running)}>"
