"""The paper's baseline system (SPEC §6): every new action interrupts what it conflicts with.

This is the comparison the paper measures the multi-agent system against, behind the
same :class:`~mentorguide.protocols.Controller` interface so the same player, robot and
metrics serve both. It *is* the multi-agent system's
:class:`~mentorguide.control.forest.AgentForest` with another conflict rule,
:func:`~mentorguide.control.policy.interrupt`: on each tag, the new action interrupts
every running action that uses at least one of its resources (the trace names the
newcomer in the ``cancel``'s ``by``). No priorities, no delay, no defaults, no
background.

So everything but the rule is shared, by construction: targets, durations, execution
under a deadline, progress, failures, the ``<exh:ID>`` composite (turn, look, point,
each a part naming its parent, one action holding all their resources until it ends),
the trace, and :meth:`stop` sending each limb to its safe pose
(:meth:`AgentForest.halt <mentorguide.control.forest.AgentForest.halt>`, as the
dispatcher does).

Priorities: the baseline has none. Every request, whatever its tag or override, runs
at the profile's ``none`` priority and the trace leaves ``priority`` out. Nothing
outranks anything, so the android's mirror delegation (which needs the preferred arm
held by a *lower* priority) never happens, as SPEC §6 has none.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from mentorguide.control.forest import AgentForest
from mentorguide.control.policy import interrupt
from mentorguide.profile import Profile
from mentorguide.protocols import Actuator, Ask, Clock, PeopleSource, Source
from mentorguide.tour import Tour
from mentorguide.trace import Trace

if TYPE_CHECKING:
    from mentorguide.control.agent import Run
    from mentorguide.language.actions import Action

__all__ = ["BaselineController"]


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
        people: PeopleSource | None = None,
    ) -> None:
        self.profile = profile
        self.clock = clock
        self.trace = trace
        self.forest = AgentForest(
            profile,
            actuator,
            clock=clock,
            trace=trace,
            tour=tour,
            seed=seed,
            policy=interrupt,
            uniform_priority=profile.priorities.none,
            same_instant="sequential",  # SPEC §4 rule 6: the baseline decides one by one
            people=people,
        )

    @property
    def running(self) -> dict[str, Run]:
        """The actions executing now (composites and their parts), by id."""
        return self.forest.alive

    def activate(self) -> None:
        """Speech starts: accept actions."""
        self.forest.set_stopped(False)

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
        return self.forest.request(action, source=source, offset=offset, planned_t=planned_t)

    def request_many(self, asks: Sequence[Ask]) -> list[str]:
        """Requests of one instant, one by one in order (the baseline keeps that rule)."""
        return self.forest.request_many(asks)

    async def settle(self) -> None:
        """Wait until nothing executes any more (the baseline has no defaults)."""
        forest = self.forest
        await forest.wait_until(lambda: not forest.alive)

    async def stop(self) -> None:
        """Stop accepting actions, cancel what runs (by ``stop``), move limbs to safe poses."""
        await self.forest.halt("stop")

    async def preempt(self) -> None:
        """Cancel every action at once (by ``preempt``), then go to the safe poses."""
        await self.forest.halt("preempt")
