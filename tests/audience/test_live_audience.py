"""Eye contact and the audience defaults follow scripted tracked people, in virtual time."""

from __future__ import annotations

import itertools
import math
from typing import Any

import pytest

from mentorguide.audience import ScriptedPeople, Track
from mentorguide.control import check_trace
from mentorguide.player.session import default_tour, run
from mentorguide.profile import Profile
from mentorguide.tour import Tour

SENTENCE = "We walk through the laboratory and look at the robots that work here every day. "
LONG = "<facial:joy> " + SENTENCE * 14  # about 60 s of speech, eye contact every few s


def _play(people: ScriptedPeople | None, tour: Tour | None = None, seed: int = 0) -> Any:
    return run(LONG, people=people, tour=tour, seed=seed)


def _eye_contact(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [
        e
        for e in events
        if e["event"] == "start" and e["action"] == "look:listener" and e["source"] == "default"
    ]


def test_gaze_targets_follow_a_moving_person(profile: Profile) -> None:
    walker = Track("p1", True, ((0.0, 2.0, -2.0, 1.6), (60.0, 2.0, 2.0, 1.6)))
    other = Track("p2", True, ((0.0, 2.5, 0.0, 1.7), (60.0, 2.5, 0.0, 1.7)))
    result = _play(ScriptedPeople([walker, other]))
    looks = [e for e in _eye_contact(result.events) if e["person"] == "p1"]
    assert len(looks) >= 3
    for e in looks:
        assert e["target"] == pytest.approx(list(walker.at(e["t"]) or ()), abs=1e-6)
    ys = [e["target"][1] for e in looks]
    assert ys == sorted(ys) and ys[-1] - ys[0] > 1.0  # the gaze moved with the person
    assert check_trace(result.events, profile) == []


def test_unengaged_person_only_when_no_engaged_one_is_left() -> None:
    a = Track("a", True, ((0.0, 2.0, 1.0, 1.6), (20.0, 2.0, 1.0, 1.6)))
    b = Track("b", True, ((0.0, 2.0, -1.0, 1.6), (20.0, 2.0, -1.0, 1.6)))
    u = Track("u", False, ((0.0, 3.0, 0.0, 1.6), (100.0, 3.0, 0.0, 1.6)))
    looks = _eye_contact(_play(ScriptedPeople([a, b, u])).events)
    before = [e["person"] for e in looks if e["t"] <= 20.0]
    after = [e["person"] for e in looks if e["t"] > 20.0]
    assert before and set(before) <= {"a", "b"} and len(set(before)) == 2
    assert after and set(after) == {"u"}


def test_eye_contact_alternates_between_engaged_people() -> None:
    a = Track("a", True, ((0.0, 2.0, 1.0, 1.6), (100.0, 2.0, 1.0, 1.6)))
    b = Track("b", True, ((0.0, 2.0, -1.0, 1.6), (100.0, 2.0, -1.0, 1.6)))
    persons = [e["person"] for e in _eye_contact(_play(ScriptedPeople([a, b])).events)]
    assert len(persons) >= 4
    assert all(x != y for x, y in itertools.pairwise(persons))


def test_nobody_tracked_uses_the_tour_positions() -> None:
    tour = default_tour()
    nobody = ScriptedPeople([Track("late", True, ((500.0, 1, 1, 1), (501.0, 1, 1, 1)))])
    looks = _eye_contact(_play(nobody, tour).events)
    assert looks
    for e in looks:
        assert isinstance(e["person"], int)
        assert tuple(e["target"]) == tour.audience[e["person"]]
    # ... exactly as without a people source
    assert looks == _eye_contact(_play(None, tour).events)


def test_a_person_who_leaves_is_not_looked_at_again() -> None:
    stays = Track("stays", True, ((0.0, 2.0, 1.0, 1.6), (100.0, 2.0, 1.0, 1.6)))
    leaves = Track("leaves", True, ((0.0, 2.0, -1.0, 1.6), (15.0, 2.0, -1.0, 1.6)))
    looks = _eye_contact(_play(ScriptedPeople([stays, leaves])).events)
    assert any(e["person"] == "leaves" for e in looks if e["t"] <= 15.0)
    assert all(e["person"] == "stays" for e in looks if e["t"] > 15.0)


def test_look_listener_in_a_scenario_looks_at_a_tracked_person() -> None:
    p = Track("p9", True, ((0.0, 1.5, 0.5, 1.5), (30.0, 1.5, 0.5, 1.5)))
    result = run("Hello <look:listener> there, my friend.", people=ScriptedPeople([p]))
    (look,) = [
        e
        for e in result.events
        if e["event"] == "start" and e["action"] == "look:listener" and e["source"] == "scenario"
    ]
    assert look["person"] == "p9" and look["target"] == [1.5, 0.5, 1.5]


def test_the_carriage_default_faces_the_tracked_groups_centre() -> None:
    a = Track("a", True, ((0.0, 1.0, 2.0, 1.6), (100.0, 1.0, 2.0, 1.6)))
    b = Track("b", True, ((0.0, 3.0, 2.0, 1.6), (100.0, 3.0, 2.0, 1.6)))
    events = _play(ScriptedPeople([a, b])).events
    turns = [
        e
        for e in events
        if e["event"] == "start" and e["action"] == "turn:audience" and e["source"] == "default"
    ]
    assert turns
    expected = math.degrees(math.atan2(2.0, 2.0))  # centre (2, 2) seen from the origin
    assert turns[0]["heading"] == pytest.approx(expected)


def test_the_carriage_follows_a_group_that_moved() -> None:
    group = Track("a", True, ((0.0, 2.0, -2.0, 1.6), (30.0, 2.0, 2.0, 1.6), (100.0, 2.0, 2.0, 1.6)))
    events = _play(ScriptedPeople([group])).events
    headings = [
        e["heading"]
        for e in events
        if e["event"] == "start" and e["action"] == "turn:audience" and e["source"] == "default"
    ]
    assert len(headings) >= 2 and headings[-1] - headings[0] > 30.0
