"""Who eye contact picks among tracked people, and the group's centre (SPEC §11)."""

from __future__ import annotations

import random

from hypothesis import given
from hypothesis import strategies as st

from mentorguide.audience import choose_person, group_centre
from mentorguide.protocols import Person

A = Person("a", (2.0, 1.0, 1.6))
B = Person("b", (2.0, -1.0, 1.6))
U = Person("u", (3.0, 0.0, 1.6), engaged=False)


def test_engaged_people_come_first_and_never_the_same_twice_when_there_is_a_choice() -> None:
    rng = random.Random(0)
    last = None
    for _ in range(50):
        pick = choose_person([A, B, U], last, rng)
        assert pick is not None and pick.id in ("a", "b") and pick.id != last
        last = pick.id


def test_a_single_engaged_person_is_looked_at_again_rather_than_an_unengaged_one() -> None:
    rng = random.Random(0)
    assert choose_person([A, U], "a", rng) == A


def test_unengaged_people_only_when_no_engaged_one_is_tracked() -> None:
    rng = random.Random(0)
    assert choose_person([U], "a", rng) == U
    assert choose_person([], "a", rng) is None


def test_the_group_centre_is_the_engaged_peoples_centre() -> None:
    assert group_centre([A, B, U]) == (2.0, 0.0, 1.6)
    assert group_centre([U]) == (3.0, 0.0, 1.6)
    assert group_centre([]) is None


def test_the_pick_does_not_depend_on_the_sources_order() -> None:
    assert choose_person([A, B], None, random.Random(3)) == choose_person(
        [B, A], None, random.Random(3)
    )


_person = st.builds(
    Person,
    st.sampled_from(["a", "b", "c", "d", "e"]),
    st.tuples(*(st.floats(-5, 5, allow_nan=False),) * 3),
    st.booleans(),
)


@given(
    st.lists(_person, max_size=6, unique_by=lambda p: p.id),
    st.none() | st.sampled_from(["a", "b", "c", "z"]),
    st.integers(0, 1000),
)
def test_eye_contact_rules_hold_for_any_audience(
    people: list[Person], last: str | None, seed: int
) -> None:
    pick = choose_person(people, last, random.Random(seed))
    if not people:
        assert pick is None
        return
    assert pick in people
    engaged = [p for p in people if p.engaged]
    if engaged:
        assert pick.engaged  # an unengaged person only when nobody engaged is tracked
    pool = engaged or people
    if any(p.id != last for p in pool):
        assert pick.id != last  # another one than last time, when there is a choice
