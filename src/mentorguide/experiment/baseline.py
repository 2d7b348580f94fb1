"""The paper's baseline system (SPEC §6): every new action interrupts what it conflicts with.

This is the comparison the paper measures the multi-agent forest against, behind the
same :class:`~mentorguide.protocols.Controller` interface so the same player, robot and
metrics serve both. Its one rule: on each tag, the new action interrupts every running
action that uses at least one of its resources (the trace names the newcomer in the
``cancel``'s ``by``). No priorities, no delay, no defaults, no background.

Everything else is shared with the multi-agent system so that only the rule differs:
targets and durations come from :class:`~mentorguide.control.commands.CommandBuilder`,
an action holds the resources of its agent's subtree, ``<exh:ID>`` is the android's
composite (turn, look, point, each a part naming its parent) as
:class:`~mentorguide.control.android.AndroidAgent` plans it, and :meth:`stop` sends
each limb to its safe pose as the dispatcher does. A composite is one action holding
the resources of all its parts until it ends (as in the forest), so a newcomer that
needs any of them interrupts the whole composite, parts included.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mentorguide.control.android import AndroidAgent
from mentorguide.control.commands import CommandBuilder, action_agent, action_tag
from mentorguide.errors import ActuatorFailed, ScenarioError
from mentorguide.language.actions import Action, Exh, Pause, Pose
from mentorguide.profile import Profile
from mentorguide.protocols import Actuator, Clock, Command, Source
from mentorguide.tour import Tour
from mentorguide.trace import Trace

__all__ = ["BaselineController"]


@dataclass(eq=False, slots=True)
class _Run:
    action_id: str
    agent: str
    tag: str
    source: str
    resources: tuple[str, ...]
    parent: _Run | None = None
    parts: list[_Run] = field(default_factory=list)
    open_parts: int = 0
    part_failed: bool = False
    duration: float = 0.0
    task: asyncio.Task[None] | None = None
    ended: bool = False
    next_mark: float = 0.25


class BaselineController:
    """The baseline controller: ``BaselineController(profile, actuator, clock=..., trace=...)``.

    ``tour`` gives exhibit and audience positions; ``seed`` fixes the random listener
    choice of ``look:listener``.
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
    ) -> None:
        self.profile = profile
        self.actuator = actuator
        self.clock = clock
        self.trace = trace
        self.tour = tour if tour is not None else Tour()
        self.builder = CommandBuilder(profile, self.tour, seed=seed)
        self.stopped = True
        self.running: dict[str, _Run] = {}
        """Top-level actions executing now, by id."""
        self._count = 0
        self._tasks: set[asyncio.Task[None]] = set()
        self._waiters: list[asyncio.Future[None]] = []
        exh_agent = profile.tag_agent("exh")
        self._android = (
            AndroidAgent(profile.agent(exh_agent), profile, self.tour)
            if exh_agent is not None and exh_agent in profile.agent_map
            else None
        )
        self._arm_resources = {
            arm: profile.subtree_resources[arm]
            for arm in (profile.tags["exh"].pointing_arms.values() if "exh" in profile.tags else ())
            if arm in profile.agent_map
        }

    # ------------------------------------------------------------------ Controller

    def activate(self) -> None:
        """Speech starts: accept actions."""
        self.stopped = False

    def request(
        self,
        action: Action,
        *,
        source: Source = "scenario",
        offset: int | None = None,
        planned_t: float | None = None,
        priority: int | None = None,
    ) -> str:
        """Start ``action`` now, interrupting every running action that shares a resource.

        ``priority`` is accepted for interface compatibility and ignored: the baseline
        has no priorities.
        """
        del priority
        aid = self._next_id()
        tag = action_tag(action)
        try:
            agent = action_agent(action, self.profile)
            if agent not in self.profile.agent_map:
                raise ScenarioError(
                    f"{action.render()}: no agent '{agent}' in {self.profile.source}"
                )
        except ScenarioError as exc:
            self._emit("request", aid, tag, "", source, (), offset=offset, planned_t=planned_t)
            self._emit("ignore", aid, tag, "", source, (), reason=f"invalid: {exc}")
            return aid
        parts: list[tuple[str, Action]] = []
        if isinstance(action, Exh) and self._android is not None:
            try:
                plan = self._android.plan(action, 0, {}, self._arm_resources)
            except ScenarioError as exc:
                self._emit(
                    "request", aid, tag, agent, source, (), offset=offset, planned_t=planned_t
                )
                self._emit("ignore", aid, tag, agent, source, (), reason=f"invalid: {exc}")
                return aid
            parts = list(plan.parts)
            res: set[str] = set()
            for part_agent, _ in parts:
                res |= self.profile.subtree_resources[part_agent]
            resources = tuple(sorted(res))
        else:
            resources = tuple(sorted(self.profile.subtree_resources[agent]))
        run = _Run(aid, agent, tag, source, resources)
        self._emit_run("request", run, offset=offset, planned_t=planned_t)
        if self.stopped and source != "stop":
            self._emit_run("ignore", run, reason="stopped")
            return aid
        if isinstance(action, Pause):
            self._emit_run("ignore", run, reason="a pause is speech, not an action")
            return aid
        wanted = set(resources)
        for other in list(self.running.values()):
            if wanted.intersection(other.resources):
                self._cancel(other, by=aid)
        if parts:
            self._start_composite(run, parts)
        else:
            self._start_leaf(run, action)
        return aid

    async def settle(self) -> None:
        """Wait until nothing executes any more (the baseline has no defaults)."""
        await self._wait_until(lambda: not self.running)

    async def stop(self) -> None:
        """Stop accepting actions, cancel what runs (by ``stop``), move limbs to safe poses."""
        await self._halt("stop")

    async def preempt(self) -> None:
        """Cancel every action at once (by ``preempt``), then go to the safe poses."""
        await self._halt("preempt")

    # ------------------------------------------------------------------ execution

    async def _halt(self, by: str) -> None:
        self.stopped = True
        for run in list(self.running.values()):
            self._cancel(run, by=by)
        await self._join()
        for spec in self.profile.agents:
            if spec.safe_pose is not None:
                self.request(Pose(agent=spec.name, name=spec.safe_pose), source="stop")
        await self._wait_until(lambda: not self.running)
        await self._join()

    def _start_leaf(self, run: _Run, action: Action) -> None:
        try:
            run.duration = self.builder.duration(action, run.agent)
            command = self.builder.build(
                run.action_id,
                action,
                agent=run.agent,
                duration=run.duration,
                resources=run.resources,
            )
        except (ScenarioError, KeyError) as exc:
            self._emit_run("ignore", run, reason=f"invalid: {exc}")
            return
        self._emit_run("start", run, duration=round(run.duration, 6))
        self._track(run)
        task = asyncio.get_running_loop().create_task(self._perform(run, command))
        run.task = task
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    def _start_composite(self, run: _Run, parts: list[tuple[str, Action]]) -> None:
        durations = [self.builder.duration(a, agent) for agent, a in parts]
        run.duration = max(durations, default=0.0)
        self._emit_run("start", run, duration=round(run.duration, 6))
        self.running[run.action_id] = run
        for part_agent, part_action in parts:
            part = _Run(
                self._next_id(),
                part_agent,
                action_tag(part_action),
                run.source,
                tuple(sorted(self.profile.subtree_resources[part_agent])),
                parent=run,
            )
            self._emit_run("request", part)
            run.parts.append(part)
            run.open_parts += 1
            self._start_leaf(part, part_action)
            if part.task is None:  # could not be built: ignored
                run.open_parts -= 1
                run.parts.remove(part)
        if run.open_parts == 0 and not run.ended:
            self._finish(run, "complete")

    def _track(self, run: _Run) -> None:
        if run.parent is None:
            self.running[run.action_id] = run

    async def _perform(self, run: _Run, command: Command) -> None:
        control = self.profile.control
        deadline = run.duration * control.timeout_factor + control.timeout_margin
        try:
            async with asyncio.timeout(deadline):
                await self.actuator.perform(command, lambda f: self._progress(run, f))
        except asyncio.CancelledError:
            if not run.ended:  # cancelled from outside (loop shutdown)
                self._finish(run, "fail", reason="cancelled outside the controller")
                raise
            return
        except TimeoutError:
            self._finish(
                run, "fail", reason=f"timeout: the actuator did not answer within {deadline:.2f} s"
            )
        except ActuatorFailed as exc:
            self._finish(run, "fail", reason=f"actuator failed: {exc}")
        except Exception as exc:  # a broken backend fails its action, not the controller
            self._finish(run, "fail", reason=f"actuator error: {type(exc).__name__}: {exc}")
        else:
            self._finish(run, "complete")

    def _progress(self, run: _Run, fraction: float) -> None:
        if run.ended or fraction < run.next_mark:
            return
        while run.next_mark <= fraction and run.next_mark < 1.0:
            run.next_mark += 0.25
        self._emit_run("progress", run, progress=round(min(fraction, 1.0), 3))

    def _finish(self, run: _Run, outcome: str, reason: str | None = None) -> None:
        if run.ended:
            return
        run.ended = True
        for part in run.parts:
            if not part.ended:
                self._finish(part, outcome, reason=f"composite {run.action_id} ended")
        self._emit_run(outcome, run, reason=reason)
        self._ended(run, outcome)

    def _cancel(self, run: _Run, *, by: str) -> None:
        if run.ended:
            return
        run.ended = True
        self._emit_run("cancel", run, by=by)
        for part in run.parts:  # a cancel runs down the composite's parts, as in the forest
            self._cancel(part, by=by)
        if run.task is not None:
            run.task.cancel()
        self._ended(run, "cancel")

    def _ended(self, run: _Run, outcome: str) -> None:
        self.running.pop(run.action_id, None)
        parent = run.parent
        if parent is not None and not parent.ended:
            parent.open_parts -= 1
            if outcome == "fail":
                parent.part_failed = True
            if parent.open_parts <= 0:
                self._finish(
                    parent,
                    "fail" if parent.part_failed else "complete",
                    reason="a part failed" if parent.part_failed else None,
                )
        if self._waiters:
            waiters, self._waiters = self._waiters, []
            for fut in waiters:
                if not fut.done():
                    fut.set_result(None)

    async def _wait_until(self, condition: Callable[[], bool]) -> None:
        loop = asyncio.get_running_loop()
        while not condition():
            fut: asyncio.Future[None] = loop.create_future()
            self._waiters.append(fut)
            try:
                await fut
            finally:
                if fut in self._waiters:
                    self._waiters.remove(fut)

    async def _join(self) -> None:
        while self._tasks:
            await asyncio.gather(*list(self._tasks), return_exceptions=True)

    # ------------------------------------------------------------------ trace

    def _next_id(self) -> str:
        self._count += 1
        return f"a{self._count}"

    def _emit_run(self, event: str, run: _Run, **extra: Any) -> None:
        self._emit(
            event,
            run.action_id,
            run.tag,
            run.agent,
            run.source,
            run.resources,
            parent=run.parent.action_id if run.parent is not None else None,
            **extra,
        )

    def _emit(
        self,
        event: str,
        aid: str,
        tag: str,
        agent: str,
        source: str,
        resources: tuple[str, ...],
        **extra: Any,
    ) -> None:
        self.trace.emit(
            event,
            t=self.clock.now(),
            agent=agent or None,
            action_id=aid,
            action=tag,
            resources=list(resources),
            source=source,
            **extra,
        )
