"""Default and background behaviour (SPEC §5), scheduled on the clock's loop timers.

An agent with a ``default`` starts it at priority 0 once nothing has run on its
resources (its subtree, and ancestors holding them) for ``default_delay`` seconds. A
default is one action per activation: a default already in place (the arm already
neutral) is not re-sent, but eye contact (``look:listener``) is: each activation is a
short gaze shift to another random listener, then the head holds it; a turn to the
audience is re-sent when the (tracked) audience has moved away from it. After
``background_delay`` seconds in default, an agent with a ``background`` list plays one
of them at random (seeded) at priority 1. Any scenario action pre-empts both at once
(the policy's rule 3); when it ends, the quiet period starts again.
"""

from __future__ import annotations

import asyncio
import random
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from mentorguide.control.agent import Run
from mentorguide.control.commands import action_agent, action_tag
from mentorguide.control.forest import AgentForest, profile_derived
from mentorguide.language import parse_action
from mentorguide.language.actions import Action, Look
from mentorguide.profile.model import Profile

__all__ = ["Defaults"]


@dataclass(eq=False)
class _AgentDefaults:
    agent: str
    resources: frozenset[str]
    default: Action | None
    default_tag: str | None
    delay: float
    duration: float | None
    background: tuple[Action, ...]
    background_delay: float
    resent: bool
    on_default: Callable[[], None]  # its timers' callbacks (see Defaults)
    on_background: Callable[[], None]
    placed: str | None = None
    in_default: bool = False
    default_timer: asyncio.TimerHandle | None = None
    background_timer: asyncio.TimerHandle | None = None


_Static = tuple[
    str, frozenset[str], Action | None, str | None, float, float | None,
    tuple[Action, ...], float, bool,
]  # fmt: skip
"""The fields of an :class:`_AgentDefaults` that come from the profile, in order."""


def _parsed_defaults(
    profile: Profile,
) -> tuple[tuple[_Static, ...], dict[str, tuple[int, ...]]]:
    """Each agent's default and background, parsed, and per resource the indices of the
    agents holding it (see :func:`~mentorguide.control.forest.profile_derived`)."""
    found: list[_Static] = []
    by_resource: dict[str, list[int]] = {r: [] for r in profile.resources}
    for spec in profile.agents:
        if spec.default is None and not spec.background:
            continue
        default = parse_action(spec.default, profile) if spec.default is not None else None
        background = tuple(parse_action(text, profile) for text in spec.background)
        agent = action_agent(default, profile) if default is not None else spec.name
        resources = profile.subtree_resources[agent]
        for r in sorted(resources):
            by_resource[r].append(len(found))
        found.append(
            (
                agent,
                resources,
                default,
                action_tag(default) if default is not None else None,
                spec.default_delay or 0.0,
                spec.default_duration,
                background,
                spec.background_delay or 0.0,
                isinstance(default, Look) and default.target == "listener",
            )
        )
    return tuple(found), {r: tuple(indices) for r, indices in by_resource.items()}


class Defaults:
    """Schedules each agent's default and background actions; a forest listener (the
    forest holds it, it holds the forest weakly: keep the forest, as the dispatcher does)."""

    def __init__(self, forest: AgentForest, *, seed: int = 0) -> None:
        # held weakly: the forest holds its listeners, and the pair in a reference cycle
        # would keep a play's objects for the collector instead of freeing them at its end
        self._forest = weakref.ref(forest)
        self.rng = random.Random(f"mentorguide-background-{seed}")
        self.active = False
        statics, by_resource = profile_derived(forest.profile, _parsed_defaults)
        self._states: list[_AgentDefaults] = []
        me = weakref.ref(self)
        for index, static in enumerate(statics):
            # its timers' callbacks, made once: they find the state by its index, and
            # these defaults weakly (a callback holding either makes a reference cycle)
            self._states.append(
                _AgentDefaults(
                    *static, partial(_default_due, me, index), partial(_background_due, me, index)
                )
            )
        self._by_resource = {
            r: tuple(self._states[i] for i in indices) for r, indices in by_resource.items()
        }
        self._affected_by: dict[tuple[str, ...], tuple[_AgentDefaults, ...]] = {}
        self._affected_by_agent: dict[str, tuple[_AgentDefaults, ...]] = {}
        self._clock = forest.clock
        self._clock_call_at = getattr(forest.clock, "call_at", None)
        forest.listeners.append(self)

    @property
    def forest(self) -> AgentForest:
        """The forest these defaults observe (it must be kept: it is held weakly here)."""
        forest = self._forest()
        if forest is None:
            raise ReferenceError("the forest of these defaults is gone")
        return forest

    # ------------------------------------------------------------------ control

    def activate(self) -> None:
        """Start the quiet periods (called when speech starts)."""
        self.active = True
        for state in self._states:
            self._schedule_default(state)

    def deactivate(self) -> None:
        """Cancel every pending default or background timer (called on stop)."""
        self.active = False
        for state in self._states:
            self._cancel_timers(state)
            state.in_default = False

    # ------------------------------------------------------------------ listener

    def on_start(self, run: Run) -> None:
        for state in self._affected(run):
            state.placed = None
            timer = state.default_timer
            if timer is not None:
                timer.cancel()
                state.default_timer = None
            if run.source == "default" and run.agent == state.agent:
                continue  # its own default: the background timer stays
            timer = state.background_timer
            if timer is not None:
                timer.cancel()
                state.background_timer = None
            state.in_default = False

    def on_end(self, run: Run, outcome: str) -> None:
        if run.started is None:  # ignored, superseded or cancelled while pending
            if self.active and run.source in ("default", "background"):
                for state in self._affected(run):
                    if state.agent == run.agent and state.default_timer is None:
                        self._schedule_default(state)
            return
        forest = self._forest()  # alive: it is the caller
        assert forest is not None
        for state in self._affected(run):
            if run.agent == state.agent and outcome == "complete":
                state.placed = run.tag  # also the safe pose of a stop: no re-send later
                if self.active and run.source == "default":
                    state.in_default = True
                    self._schedule_background(state)
            if self.active and not forest.busy(state.resources):
                self._schedule_default(state)

    # ------------------------------------------------------------------ timers

    def _affected(self, run: Run) -> tuple[_AgentDefaults, ...]:
        """The agents whose quiet period ``run`` touches, in the order of its sorted
        resources (timers are set in a fixed order); worked out once per resource set
        (every start and end asks), found by agent for a run without a plan (its
        resources are its agent's)."""
        if run.plan is None:
            found = self._affected_by_agent.get(run.agent)
            if found is None:
                found = self._affected_by_agent[run.agent] = self._affected_by_resources(run)
            return found
        return self._affected_by_resources(run)

    def _affected_by_resources(self, run: Run) -> tuple[_AgentDefaults, ...]:
        resources = tuple(run.trace_resources)
        found = self._affected_by.get(resources)
        if found is None:
            seen: dict[int, _AgentDefaults] = {}
            for r in resources:
                for s in self._by_resource.get(r, ()):
                    seen.setdefault(id(s), s)
            found = self._affected_by[resources] = tuple(seen.values())
        return found

    def _fire_default(self, state: _AgentDefaults) -> None:
        state.default_timer = None
        forest = self._forest()  # None: the forest was dropped, nobody drives it any more
        if forest is None or not self._may_run(forest, state) or state.default is None:
            return
        in_place = state.placed == state.default_tag and not state.resent
        if in_place and forest.builder.in_place(state.default):
            state.in_default = True
            self._schedule_background(state)
            return
        forest.request(state.default, source="default", duration=state.duration)

    def _fire_background(self, state: _AgentDefaults) -> None:
        state.background_timer = None
        forest = self._forest()
        if forest is None or not self._may_run(forest, state, forest.priorities.default):
            return
        if not state.in_default and state.default is not None:
            return
        choice = self.rng.choice(state.background)
        forest.request(choice, source="background")

    def _may_run(
        self, forest: AgentForest, state: _AgentDefaults, above: int | None = None
    ) -> bool:
        agent = forest.agents[state.agent]
        return self.active and not agent.stopped and not forest.busy(state.resources, above)

    def _schedule_default(self, state: _AgentDefaults) -> None:
        if state.default is None:
            if state.background and state.background_timer is None:
                state.in_default = True
                self._schedule_background(state)
            return
        timer = state.default_timer
        if timer is not None:
            timer.cancel()
        state.default_timer = self._call_later(state.delay, state.on_default)

    def _schedule_background(self, state: _AgentDefaults) -> None:
        if not state.background or state.background_timer is not None:
            return
        state.background_timer = self._call_later(state.background_delay, state.on_background)

    def _call_later(self, delay: float, callback: Callable[[], None]) -> asyncio.TimerHandle:
        clock = self._clock
        call_at = self._clock_call_at
        if call_at is not None:
            handle: asyncio.TimerHandle = call_at(clock.now() + delay, callback)
            return handle
        return asyncio.get_running_loop().call_later(delay, callback)

    @staticmethod
    def _cancel(state: _AgentDefaults, which: str) -> None:
        handle: asyncio.TimerHandle | None = getattr(state, which)
        if handle is not None:
            handle.cancel()
            setattr(state, which, None)

    def _cancel_timers(self, state: _AgentDefaults) -> None:
        self._cancel(state, "default_timer")
        self._cancel(state, "background_timer")


def _default_due(defaults: weakref.ref[Defaults], index: int) -> None:
    """A default timer's callback (``None``: the defaults were dropped, nobody drives them)."""
    found = defaults()
    if found is not None:
        found._fire_default(found._states[index])


def _background_due(defaults: weakref.ref[Defaults], index: int) -> None:
    """A background timer's callback."""
    found = defaults()
    if found is not None:
        found._fire_background(found._states[index])
