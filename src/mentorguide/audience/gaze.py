"""Who to look at, and where the group is, from the tracked people (SPEC §11).

Pure functions, so the rules are tested without a clock or a robot: eye contact picks
among the tracked *engaged* people first, another one than the last person looked at
when there is a choice; an unengaged person only when nobody engaged is tracked. The
group's centre is the centre of the engaged people (of everybody tracked when nobody is
engaged). A person who is no longer tracked is simply not among the choices.
"""

from __future__ import annotations

import random
from collections.abc import Sequence

from mentorguide.protocols import Person

__all__ = ["choose_person", "group_centre"]


def choose_person(people: Sequence[Person], last: str | None, rng: random.Random) -> Person | None:
    """The next person for eye contact, or ``None`` when nobody is tracked."""
    engaged = [p for p in people if p.engaged]
    pool = engaged or list(people)
    if not pool:
        return None
    others = [p for p in pool if p.id != last] or pool
    others.sort(key=lambda p: p.id)  # the rng's pick does not depend on the source's order
    return rng.choice(others)


def group_centre(people: Sequence[Person]) -> tuple[float, float, float] | None:
    """The centre of the engaged people (everybody tracked if none is), ``None`` if nobody."""
    group = [p for p in people if p.engaged] or list(people)
    if not group:
        return None
    n = len(group)
    return (
        sum(p.head[0] for p in group) / n,
        sum(p.head[1] for p in group) / n,
        sum(p.head[2] for p in group) / n,
    )
