"""The exhibit composite's plan: geometry and mirror delegation (SPEC §4 rule 4)."""

from __future__ import annotations

from typing import Any

import pytest

from mentorguide.control.android import AndroidAgent
from mentorguide.control.commands import exhibit_plan
from mentorguide.control.policy import Entry
from mentorguide.language.actions import Exh, Look, Point, Turn
from mentorguide.profile import Profile
from mentorguide.tour import Tour


def _android(profile: Profile, tour: Tour) -> AndroidAgent:
    return AndroidAgent(profile.agent_map["android"], profile, tour)


def _arms(profile: Profile) -> dict[str, frozenset[str]]:
    return {a: profile.subtree_resources[a] for a in ("right_arm", "left_arm")}


def _holding(profile: Profile, **agents: tuple[int, str]) -> dict[str, list[Entry]]:
    index: dict[str, list[Entry]] = {}
    for i, (agent, (priority, source)) in enumerate(agents.items()):
        e = Entry(f"a{i + 1}", agent, priority, profile.subtree_resources[agent], source, 2.0, 0.0)
        for r in e.resources:
            index.setdefault(r, []).append(e)
    return index


def test_parts_turn_look_and_point(profile: Profile, tour: Tour) -> None:
    plan = _android(profile, tour).plan(Exh(exhibit="soft_gripper"), 4, {}, _arms(profile))
    agents = plan.agents
    assert agents == ("carriage", "head", "right_arm")
    turn, look, point = (action for _, action in plan.parts)
    assert isinstance(turn, Turn) and isinstance(look, Look) and isinstance(point, Point)
    assert look.target == "soft_gripper" and point.target == "soft_gripper"
    assert not plan.delegated


@pytest.mark.parametrize("other", [None, (0, "default")])
def test_busy_preferred_arm_delegates_to_a_free_mirror(
    profile: Profile, tour: Tour, other: tuple[int, str] | None
) -> None:
    held = {"right_arm": (3, "scenario")} | ({"left_arm": other} if other else {})
    plan = _android(profile, tour).plan(
        Exh(exhibit="soft_gripper"), 4, _holding(profile, **held), _arms(profile)
    )
    assert plan.delegated and plan.arm == "left_arm" and plan.preferred == "right_arm"
    assert plan.busy_with == "a1"


def test_background_counts_as_busy_for_the_preferred_arm(profile: Profile, tour: Tour) -> None:
    held = _holding(profile, right_arm=(1, "background"))
    plan = _android(profile, tour).plan(Exh(exhibit="soft_gripper"), 4, held, _arms(profile))
    assert plan.arm == "left_arm"


@pytest.mark.parametrize(
    "held",
    [
        {"right_arm": (0, "default")},  # preferred arm only in default: it is pre-empted
        {"right_arm": (3, "scenario"), "left_arm": (2, "scenario")},  # both busy
        {"right_arm": (3, "scenario"), "left_arm": (1, "background")},  # mirror not free
        {"right_arm": (5, "scenario")},  # higher priority: the normal rule ignores the exh
        {"both_arms": (3, "scenario")},  # one action holds both arms
    ],
)
def test_no_delegation(profile: Profile, tour: Tour, held: dict[str, tuple[int, str]]) -> None:
    plan = _android(profile, tour).plan(
        Exh(exhibit="soft_gripper"), 4, _holding(profile, **held), _arms(profile)
    )
    assert not plan.delegated and plan.arm == "right_arm"


def test_pointing_during_another_animation_uses_the_mirror_arm(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        gesture = h.req("anim:right_arm;count_on_fingers;1")
        await h.at(0.5)
        exh = h.req("exh:soft_gripper")  # y < 0: on the right
        (delegate,) = h.of(exh, "delegate")
        assert delegate["delegate"] == "left_arm"
        assert gesture in delegate["reason"]
        (point,) = h.events("start", parent=exh, agent="left_arm")
        assert point["action"] == "point:left_arm;soft_gripper"
        assert {e["agent"] for e in h.events("start", parent=exh)} == {
            "carriage",
            "head",
            "left_arm",
        }
        await h.at(6.0)
        assert h.outcome(gesture)["event"] == "complete"  # nothing interrupted
        assert h.outcome(exh)["event"] == "complete"
        assert h.problems() == []

    run(body)


def test_pointing_with_both_arms_busy_cancels_the_preferred_arms_gesture(
    make: Any, run: Any
) -> None:
    async def body() -> None:
        h = make()
        right = h.req("anim:right_arm;count_on_fingers;1")
        left = h.req("anim:left_arm;wave;1")
        await h.at(0.5)
        exh = h.req("exh:soft_gripper")
        assert not h.of(exh, "delegate")
        assert h.outcome(right)["by"] == exh
        await h.at(1.0)
        assert not h.of(left, "cancel")
        (point,) = h.events("start", parent=exh, agent="right_arm")
        assert point["action"] == "point:right_arm;soft_gripper"
        await h.at(6.0)
        assert h.problems() == []

    run(body)


def test_exhibit_on_the_left_points_with_the_left_arm(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        exh = h.req("exh:quadruped_robot")
        assert h.events("start", parent=exh, agent="left_arm")
        (turn,) = h.events("start", parent=exh, agent="carriage")
        assert turn["resources"] == ["carriage"]
        await h.at(5.0)
        assert h.outcome(exh)["event"] == "complete"

    run(body)


def test_rule4_composite_parts_use_the_planned_geometry(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        heading, arm, _ = exhibit_plan(h.profile, h.tour, "quadruped_robot")
        exh = h.req("exh:quadruped_robot")
        await h.at(5.0)
        commands = {e.command.agent: e.command for e in h.robot.log if e.command.action_id != exh}
        ex = h.tour.exhibit("quadruped_robot")
        assert commands["carriage"].angle_deg == pytest.approx(heading, abs=0.05)
        assert commands["head"].target == ex.position
        assert commands[arm].kind == "point" and commands[arm].target == ex.position
        assert h.outcome(exh)["event"] == "complete"

    run(body)


def test_rule4_delegate_is_traced_only_when_the_mirror_arm_takes_over(make: Any, run: Any) -> None:
    """An exh that is then ignored never took the pointing over: no ``delegate``."""

    async def body() -> None:
        h = make()
        h.req("anim:head;look_around;1", priority=5)  # the head is taken: exh is ignored
        h.req("anim:right_arm;count_on_fingers;1")  # the preferred arm is busy
        await h.at(0.5)
        exh = h.req("exh:soft_gripper")
        assert h.outcome(exh)["event"] == "ignore"
        assert not h.of(exh, "delegate")
        assert h.problems() == []

    run(body)


def test_rule4_delayed_exh_decides_its_arm_when_it_starts(make: Any, run: Any) -> None:
    """Delayed behind a nearly finished head gesture, the exh chooses its arm when it
    is handled again: the preferred arm is free by then, so nothing is delegated."""

    async def body() -> None:
        h = make()
        h.req("anim:head;look_around;1")  # 2.4 s
        h.req("anim:right_arm;wave;1")  # 2.0 s: ends before the head's gesture
        await h.at(2.0)
        exh = h.req("exh:soft_gripper")  # the head is 83 % done: delayed
        assert h.of(exh, "delay")
        await h.at(6.0)
        assert not h.of(exh, "delegate")
        (point,) = h.events("start", parent=exh, agent="right_arm")
        assert point["t"] == pytest.approx(2.4)
        assert h.outcome(exh)["event"] == "complete"
        assert h.problems() == []

    run(body)


def test_rule4_replanned_exh_ignored_for_the_arm_it_needs_then_passes_check_trace(
    make: Any, run: Any
) -> None:
    """Hypothesis's case: an exh delayed while delegated to the left arm is planned
    again when its blocker ends; by then a priority-5 pose holds the right arm and the
    left arm's turn is gone, so it wants the right arm and is ignored for that pose.
    The ignore names the resources it was decided on, and check_trace (I3) judges it
    on those, not on the request's (was: 'does not conflict with it then')."""

    async def body() -> None:
        h = make()
        first = h.req("exh:surgical_robot_model", priority=0)
        await h.at(0.15)
        exh = h.req("exh:surgical_robot_model")  # the turn is 75 % done: delayed
        (request,) = h.of(exh, "request")
        assert "left_arm" in request["resources"]  # planned on the mirror arm
        assert h.of(exh, "delay")
        pose = h.req("pose:right_arm;neutral", priority=5)  # cancels the first exh
        assert h.outcome(first)["by"] == pose
        ignore = h.outcome(exh)
        assert ignore["event"] == "ignore" and ignore["reason"] == pose
        assert "right_arm" in ignore["resources"] and "left_arm" not in ignore["resources"]
        await h.at(3.0)
        assert h.problems() == []

    run(body)


@pytest.mark.parametrize(
    "exhibit,heading,arm",
    [("left", 45.0, "left_arm"), ("right", -45.0, "right_arm"), ("ahead", 0.0, "right_arm")],
)
def test_rule4_exh_on_the_robot_turns_halfway_and_points_with_the_arm_on_its_side(
    make: Any, run: Any, exhibit: str, heading: float, arm: str
) -> None:
    """End to end on the simulated robot: audience straight ahead, exhibits on the left,
    on the right and straight ahead (a tie: the right arm)."""
    room = Tour.model_validate(
        {
            "audience": [[2.0, -0.5, 1.6], [2.0, 0.5, 1.6]],
            "exhibit": [
                {"id": "left", "position": [0.0, 3.0, 1.0]},
                {"id": "right", "position": [0.0, -3.0, 1.0]},
                {"id": "ahead", "position": [4.0, 0.0, 1.0]},
            ],
        }
    )

    async def body() -> None:
        h = make(tour_=room)
        exh = h.req(f"exh:{exhibit}")
        await h.at(4.0)
        (point,) = h.events("start", parent=exh, agent=arm)
        assert point["action"] == f"point:{arm};{exhibit}"
        (turn,) = [e.command for e in h.robot.log if e.command.agent == "carriage"]
        assert turn.angle_deg == pytest.approx(heading)
        assert h.robot.state.torso_deg == pytest.approx(heading)
        assert h.outcome(exh)["event"] == "complete"
        assert h.problems() == []

    run(body)
