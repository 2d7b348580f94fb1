"""The live audience (SPEC §11): tracked people replace the tour's fixed listener positions.

A :class:`~mentorguide.protocols.PeopleSource` says who is tracked at a time: a scripted
file (:class:`ScriptedPeople`, ``--people FILE.toml``), the Zenoh key
``mentorguide/<robot_id>/people`` (:class:`mentorguide.audience.zenoh.ZenohPeople`) or
ROS4HRI-style topics (:class:`mentorguide.audience.ros.RosPeople`). The command builder
asks it whenever a target depends on the listeners (:mod:`mentorguide.audience.gaze`).
"""

from __future__ import annotations

from mentorguide.audience.gaze import choose_person, group_centre
from mentorguide.audience.scripted import (
    ScriptedPeople,
    ShiftedPeople,
    Track,
    load_people,
    parse_people,
)
from mentorguide.protocols import PeopleSource, Person

__all__ = [
    "PeopleSource",
    "Person",
    "ScriptedPeople",
    "ShiftedPeople",
    "Track",
    "choose_person",
    "group_centre",
    "load_people",
    "parse_people",
]
