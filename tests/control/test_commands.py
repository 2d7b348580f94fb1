"""Target resolution, durations and the exhibit geometry."""

from __future__ import annotations

import dataclasses
import itertools
import math

import pytest

from mentorguide.control.commands import CommandBuilder, build_command, exhibit_plan, wrap_deg
from mentorguide.errors import ScenarioError
from mentorguide.language import parse_action
from mentorguide.language.actions import Point
from mentorguide.profile import Profile
from mentorguide.protocols import Command
from mentorguide.tour import Tour


def test_listener_is_another_one_than_before(profile: Profile, tour: Tour) -> None:
    b = CommandBuilder(profile, tour, seed=1)
    picks = [b.build(f"a{i}", parse_action("look:listener", profile)).target for i in range(30)]
    assert all(p in tour.audience for p in picks)
    assert all(x != y for x, y in itertools.pairwise(picks))
    assert len(set(picks)) > 2


@pytest.mark.parametrize(
    "tag",
    [
        "pose:right_arm;raised",
        "anim:right_arm;wave;2",
        "facial:joy",
        "brows:up",
        "eyes:warm",
        "look:listener",
        "look:soft_gripper",
        "turn:30",
        "point",
    ],
)
def test_built_commands_equal_commands_made_by_init(profile: Profile, tour: Tour, tag: str) -> None:
    """The builder sets a command's slots itself (no frozen ``__init__``): every field
    set, the same object ``Command(...)`` makes from them."""
    action = (
        Point(agent="right_arm", target="soft_gripper")
        if tag == "point"
        else parse_action(tag, profile)
    )
    built = CommandBuilder(profile, tour, seed=2).build("a7", action)
    values = {f.name: getattr(built, f.name) for f in dataclasses.fields(Command)}
    assert type(built) is Command
    assert built == Command(**values) and hash(built) == hash(Command(**values))
    assert values["kind"] == tag.split(":")[0] and values["action_id"] == "a7"


def test_exhibit_targets_become_positions_and_bearings(profile: Profile, tour: Tour) -> None:
    b = CommandBuilder(profile, tour)
    ex = tour.exhibit("soft_gripper")
    assert ex is not None
    look = b.build("a1", parse_action("look:soft_gripper", profile))
    assert look.target == ex.position and look.agent == "head" and look.duration == 0.6
    turn = b.build("a2", parse_action("turn:soft_gripper", profile))
    assert turn.angle_deg == pytest.approx(math.degrees(math.atan2(-3.2, 5.2)))


def test_turn_duration_follows_the_angle_change(profile: Profile, tour: Tour) -> None:
    b = CommandBuilder(profile, tour)
    first = b.build("a1", parse_action("turn:90", profile))
    assert first.duration == pytest.approx(1.5)  # 90° at 60°/s
    second = b.build("a2", parse_action("turn:-90", profile))
    assert second.duration == pytest.approx(3.0)
    third = b.build("a3", parse_action("turn:-90", profile))
    assert third.duration == pytest.approx(0.2)  # min_duration
    audience = b.build("a4", parse_action("turn:audience", profile))
    assert audience.angle_deg == pytest.approx(tour.bearing_deg(tour.audience_centre))


def test_catalog_durations(profile: Profile, tour: Tour) -> None:
    def dur(text: str) -> float:
        return build_command("a1", parse_action(text, profile), profile, tour).duration

    assert dur("anim:right_arm;wave;3") == pytest.approx(6.0)
    assert dur("pose:both_arms;open_arms") == 1.0
    assert dur("facial:joy") == 0.4
    assert dur("brows:up") == 0.3
    assert dur("eyes:warm") == 0.2
    cmd = build_command("a1", parse_action("pose:both_arms;open_arms", profile), profile, tour)
    assert (cmd.kind, cmd.name, cmd.agent) == ("pose", "open_arms", "both_arms")
    assert set(cmd.resources) == {"right_arm", "left_arm"}


def test_unknown_exhibit_is_a_scenario_error(profile: Profile, tour: Tour) -> None:
    with pytest.raises(ScenarioError, match="no exhibit 'atlantis'"):
        CommandBuilder(profile, tour).turn_angle("atlantis")


@pytest.mark.parametrize(
    "exhibit,arm",
    [("soft_gripper", "right_arm"), ("quadruped_robot", "left_arm"), ("mentor1_robot", "left_arm")],
)
def test_pointing_arm_is_on_the_exhibits_side(
    profile: Profile, tour: Tour, exhibit: str, arm: str
) -> None:
    heading, preferred, mirror = exhibit_plan(profile, tour, exhibit)
    assert preferred == arm and mirror != arm
    ex = tour.exhibit(exhibit)
    assert ex is not None
    audience = tour.bearing_deg(tour.audience_centre)
    target = tour.bearing_deg(ex.position)
    assert wrap_deg(heading - audience) == pytest.approx(wrap_deg(target - heading))


def test_tie_goes_to_the_right_arm(profile: Profile) -> None:
    tour = Tour.model_validate(
        {"audience": [[2.0, 0.0, 1.6]], "exhibit": [{"id": "ahead", "position": [4.0, 0.0, 1.0]}]}
    )
    assert exhibit_plan(profile, tour, "ahead")[1] == "right_arm"


def _room(audience: list[list[float]], exhibit: list[float]) -> Tour:
    return Tour.model_validate(
        {"audience": audience, "exhibit": [{"id": "x", "position": exhibit}]}
    )


@pytest.mark.parametrize(
    "audience,exhibit,heading,arm",
    [
        ([[2.0, 0.0, 1.6]], [0.0, 3.0, 1.0], 45.0, "left_arm"),  # exhibit on the left
        ([[2.0, 0.0, 1.6]], [0.0, -3.0, 1.0], -45.0, "right_arm"),  # on the right
        ([[2.0, 0.0, 1.6]], [5.0, 0.0, 1.0], 0.0, "right_arm"),  # straight ahead: tie
        # exhibit straight ahead, audience to the left: the heading is left of the
        # exhibit, so the exhibit is on the right of the heading
        ([[2.0, 2.0, 1.6]], [5.0, 0.0, 1.0], 22.5, "right_arm"),
        ([[2.0, -2.0, 1.6]], [5.0, 0.0, 1.0], -22.5, "left_arm"),
        # audience ahead-left, exhibit far to the right: a wide half-way
        ([[2.0, 2.0, 1.6]], [0.0, -3.0, 1.0], -22.5, "right_arm"),
    ],
)
def test_rule4_heading_halfway_and_arm_on_the_exhibits_side(
    profile: Profile, audience: list[list[float]], exhibit: list[float], heading: float, arm: str
) -> None:
    got_heading, preferred, mirror = exhibit_plan(profile, _room(audience, exhibit), "x")
    assert got_heading == pytest.approx(heading)
    assert (preferred, mirror) == (arm, "left_arm" if arm == "right_arm" else "right_arm")
