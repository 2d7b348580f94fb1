"""Fixtures for control tests: a dispatcher on the simulated robot, in virtual time."""

from __future__ import annotations

from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import pytest

from mentorguide.backends.sim import Fault, SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.language import parse_action
from mentorguide.profile import Profile
from mentorguide.protocols import Actuator
from mentorguide.tour import Tour
from mentorguide.trace import Trace


@dataclass
class Harness:
    """A dispatcher, its trace and its robot, with small helpers for assertions."""

    profile: Profile
    tour: Tour
    clock: LoopClock
    trace: Trace
    robot: Actuator
    dispatcher: Dispatcher
    ids: dict[str, str] = field(default_factory=dict)

    def req(self, text: str, **kwargs: Any) -> str:
        return self.dispatcher.request(parse_action(text, self.profile), **kwargs)

    async def at(self, t: float) -> None:
        await self.clock.sleep_until(t)

    def of(self, aid: str, *kinds: str) -> list[dict[str, Any]]:
        return [
            e
            for e in self.trace.events
            if e.get("action_id") == aid and (not kinds or e["event"] in kinds)
        ]

    def outcome(self, aid: str) -> dict[str, Any]:
        ends = self.of(aid, "ignore", "complete", "cancel", "fail")
        assert len(ends) == 1, f"{aid}: terminal events {ends}"
        return ends[0]

    def events(self, kind: str, **match: Any) -> list[dict[str, Any]]:
        return [
            e
            for e in self.trace.events
            if e["event"] == kind and all(e.get(k) == v for k, v in match.items())
        ]

    def problems(self) -> list[str]:
        return check_trace(self.trace.events, self.profile)


Make = Callable[..., Harness]


@pytest.fixture
def tour(corpus: Any) -> Tour:
    return corpus.tour  # type: ignore[no-any-return]


@pytest.fixture
def make(profile: Profile, tour: Tour) -> Make:
    """``make(faults=..., seed=..., activate=True, robot=None, profile=None)`` inside a loop."""

    def _make(
        *,
        faults: Sequence[Fault] = (),
        seed: int = 0,
        activate: bool = True,
        robot: Actuator | None = None,
        prof: Profile | None = None,
        tour_: Tour | None = None,
    ) -> Harness:
        p = prof if prof is not None else profile
        clock = LoopClock()
        clock.start()
        trace = Trace()
        body = robot if robot is not None else SimRobot(p, faults=faults)
        d = Dispatcher(p, body, clock=clock, trace=trace, tour=tour_ or tour, seed=seed)
        if activate:
            d.activate()
        return Harness(p, tour_ or tour, clock, trace, body, d)

    return _make


@pytest.fixture
def run() -> Callable[[Callable[[], Awaitable[Any]]], Any]:
    """Run an async test body in virtual time."""

    def _run(body: Callable[[], Awaitable[Any]]) -> Any:
        return VirtualClock().run(body)

    return _run
