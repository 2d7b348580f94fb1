"""The dispatcher: the multi-agent :class:`~mentorguide.protocols.Controller` the player drives.

It puts an :class:`~mentorguide.control.forest.AgentForest` and its
:class:`~mentorguide.control.defaults.Defaults` behind the five calls of the protocol
(SPEC §5): all agents are stopped before a scenario; :meth:`Dispatcher.activate` at
speech start; :meth:`Dispatcher.request` at each tag; :meth:`Dispatcher.settle` after
speech until only defaults and background run; :meth:`Dispatcher.stop` stops every
agent and sends each limb to its safe pose; :meth:`Dispatcher.preempt` cancels
everything at once, then does the same.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from mentorguide.control.defaults import Defaults
from mentorguide.control.forest import AgentForest
from mentorguide.profile.model import Profile
from mentorguide.protocols import Actuator, Ask, Clock, PeopleSource, Source
from mentorguide.tour import Tour
from mentorguide.trace import Trace

if TYPE_CHECKING:
    from mentorguide.language.actions import Action

__all__ = ["Dispatcher"]


class Dispatcher:
    """Multi-agent control of one robot: ``Dispatcher(profile, actuator, clock=..., trace=...)``.

    ``seed`` fixes every random choice (listeners, background actions), so the same
    requests at the same times give the same trace. ``people`` is the live audience
    (SPEC §11): eye contact and the audience targets follow the tracked people.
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
            profile, actuator, clock=clock, trace=trace, tour=tour, seed=seed, people=people
        )
        self.defaults = Defaults(self.forest, seed=seed)

    @property
    def active(self) -> bool:
        return self.defaults.active

    def activate(self) -> None:
        """Wake every agent (speech starts) and start the default quiet periods."""
        self.forest.set_stopped(False)
        self.defaults.activate()

    def request(
        self,
        action: Action,
        *,
        source: Source = "scenario",
        offset: int | None = None,
        planned_t: float | None = None,
        priority: int | None = None,
    ) -> str:
        """Decide ``action`` now and return its action id (``priority`` overrides the tag's)."""
        return self.forest.request(
            action, source=source, priority=priority, offset=offset, planned_t=planned_t
        )

    def request_many(self, asks: Sequence[Ask]) -> list[str]:
        """Decide requests of one instant together (SPEC §4 rule 6; the profile's
        ``same_instant = "sequential"`` decides them one by one) and return their ids."""
        return self.forest.request_many(asks)

    async def settle(self) -> None:
        """Wait until every agent is idle, in default or in background (priority ≤ 1)."""
        ceiling = self.profile.priorities.background
        forest = self.forest
        await forest.wait_until(
            lambda: all(
                run.priority <= ceiling and run.started is not None for run in forest.alive.values()
            )
        )

    async def stop(self) -> None:
        """Stop every agent, cancel what still runs (by ``stop``), move limbs to safe poses."""
        await self._halt("stop")

    async def preempt(self) -> None:
        """Cancel every action at once (by ``preempt``), then stop with the safe poses."""
        await self._halt("preempt")

    async def _halt(self, by: str) -> None:
        self.defaults.deactivate()
        await self.forest.halt(by)
