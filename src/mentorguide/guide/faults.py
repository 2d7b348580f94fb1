"""Fault injection for tours (tests and demos): ``nav:ID``, ``nav-once:ID``,
``robot-lost:T:S`` (SPEC §10 recovery)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from mentorguide.errors import ScenarioError
from mentorguide.tour import Tour

__all__ = ["TourFaults", "parse_fault"]


@dataclass
class TourFaults:
    """Faults to inject: navigation goals that fail (exhibit id → times, ``None`` =
    always) and robot losses (tour time, seconds)."""

    nav: dict[str, int | None] = field(default_factory=dict)
    losses: list[tuple[float, float]] = field(default_factory=list)

    def nav_faults(self, tour: Tour) -> list[object]:
        """The simulated robot's :class:`~mentorguide.backends.sim.NavFault` s."""
        from mentorguide.backends.sim import NavFault

        out: list[object] = []
        for exhibit_id, times in self.nav.items():
            ex = tour.exhibit(exhibit_id)
            spec = f"--fault {'nav' if times is None else 'nav-once'}:{exhibit_id}"
            if ex is None or ex.stand is None:
                raise ScenarioError(
                    f"{spec}: the tour has no exhibit '{exhibit_id}' with "
                    f"a stand (exhibits with stands: "
                    f"{', '.join(e.id for e in tour.exhibits if e.stand is not None) or 'none'})"
                )
            out.append(
                NavFault(
                    goal=(ex.stand[0], ex.stand[1]),
                    times=times,
                    message=spec,
                )
            )
        return out


def parse_fault(specs: Sequence[str]) -> TourFaults:
    """``["nav:soft_gripper", "nav-once:exoskeleton", "robot-lost:40:5"]`` → TourFaults."""
    faults = TourFaults()
    for spec in specs:
        kind, _, rest = spec.partition(":")
        if kind in ("nav", "nav-once") and rest:
            faults.nav[rest] = None if kind == "nav" else 1
            continue
        if kind == "robot-lost":
            parts = rest.split(":")
            try:
                at, seconds = float(parts[0]), float(parts[1])
                ok = len(parts) == 2 and math.isfinite(at) and math.isfinite(seconds)
            except (ValueError, IndexError):
                ok = False
            if ok and at >= 0 and seconds > 0:
                faults.losses.append((at, seconds))
                continue
        raise ScenarioError(
            f"--fault {spec!r}: expected nav:ID (navigation to ID always fails), nav-once:ID "
            "(fails once) or robot-lost:T:S (the robot is gone from tour time T for S seconds)"
        )
    return faults
