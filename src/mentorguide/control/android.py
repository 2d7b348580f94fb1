"""The android agent's composite ``<exh:ID>`` and its mirror delegation (SPEC §4 rule 4).

The carriage turns to the heading halfway between the audience centre and the exhibit
(the guide keeps its audience in view), the head looks at the exhibit, and the arm on
the exhibit's side of that heading points at it (a tie goes right). When that arm is
busy with a lower-priority action and the other arm is free (idle or in default), the
mirror arm points instead, so nothing is interrupted. Each part is an action of its own
naming the composite as its parent; the composite holds only the resources its parts use.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from mentorguide.control.agent import Agent
from mentorguide.control.commands import exhibit_plan
from mentorguide.control.policy import Entry
from mentorguide.language.actions import Action, Exh, Look, Point, Turn, format_number
from mentorguide.profile.model import AgentSpec, Profile
from mentorguide.tour import Tour, Vec3

__all__ = ["AndroidAgent", "ExhibitPlan"]


@dataclass(frozen=True, slots=True)
class ExhibitPlan:
    """The parts of one ``<exh:ID>``: (agent, action) pairs, and the arm choice."""

    parts: tuple[tuple[str, Action], ...]
    arm: str
    preferred: str
    delegated: bool
    busy_with: str | None = None

    @property
    def agents(self) -> tuple[str, ...]:
        return tuple(agent for agent, _ in self.parts)


class AndroidAgent(Agent):
    """The root agent that runs composite exhibit interactions."""

    def __init__(self, spec: AgentSpec, profile: Profile, tour: Tour) -> None:
        super().__init__(spec, profile)
        self.tour = tour
        self.turn_agent = profile.tag_agent("turn")
        self.look_agent = profile.tag_agent("look")
        self.audience_centre: Callable[[], Vec3] | None = None
        """Where the audience is now (the forest sets it: the tracked group, else the tour's)."""
        # the parts of each (heading, exhibit, arm) planned so far: an exhibit shown again,
        # or planned again as the arms change, reuses its actions (three models built less)
        self._parts: dict[tuple[float, str, str], tuple[tuple[str, Action], ...]] = {}

    def plan(
        self,
        action: Exh,
        priority: int,
        holders: Mapping[str, Iterable[Entry]],
        arm_resources: Mapping[str, frozenset[str]],
    ) -> ExhibitPlan:
        """Choose the parts of ``action`` given who holds what right now."""
        centre = self.audience_centre() if self.audience_centre is not None else None
        heading, preferred, mirror = exhibit_plan(self.profile, self.tour, action.exhibit, centre)
        arm, delegated, busy_with = preferred, False, None
        blocker = _busiest(holders, arm_resources[preferred])
        if (
            blocker is not None
            and blocker.priority < priority
            and _is_free(holders, arm_resources[mirror])
        ):
            arm, delegated, busy_with = mirror, True, blocker.action_id
        key = (heading, action.exhibit, arm)
        parts = self._parts.get(key)
        if parts is None:
            built: list[tuple[str, Action]] = []
            if self.turn_agent is not None:
                built.append((self.turn_agent, Turn(target=format_number(round(heading, 1)))))
            if self.look_agent is not None:
                built.append((self.look_agent, Look(target=action.exhibit)))
            built.append((arm, Point(agent=arm, target=action.exhibit)))
            parts = self._parts[key] = tuple(built)
        return ExhibitPlan(parts, arm, preferred, delegated, busy_with)


def _busiest(holders: Mapping[str, Iterable[Entry]], resources: frozenset[str]) -> Entry | None:
    """The highest-priority action holding one of ``resources`` that is not a default."""
    best: Entry | None = None
    for r in sorted(resources):
        for e in holders.get(r, ()):
            if e.source == "default":
                continue
            if best is None or e.priority > best.priority:
                best = e
    return best


def _is_free(holders: Mapping[str, Iterable[Entry]], resources: frozenset[str]) -> bool:
    """Idle or in default: nothing but default actions hold ``resources``."""
    return all(e.source == "default" for r in resources for e in holders.get(r, ()))
