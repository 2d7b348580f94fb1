"""SPEC §4 rule 6: requests of one clock instant are decided together, highest priority
first; one that an earlier winner would pre-empt at once is ignored (``same_instant``)."""

from __future__ import annotations

from typing import Any

import pytest

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import check_trace
from mentorguide.experiment.baseline import BaselineController
from mentorguide.language import parse_action
from mentorguide.profile import Profile
from mentorguide.protocols import Ask
from mentorguide.trace import Trace


def _batch(h: Any, *texts: str) -> list[str]:
    return h.dispatcher.request_many([Ask(parse_action(t, h.profile)) for t in texts])


def test_a_lower_request_of_the_same_instant_is_ignored_naming_the_winner(
    make: Any, run: Any
) -> None:
    async def body() -> None:
        h = make()
        pose, anim = _batch(h, "pose:right_arm;raised", "anim:right_arm;wave;1")
        end = h.outcome(pose)
        assert end["event"] == "ignore"
        assert (end["reason"], end["rule"], end["by"]) == ("same_instant", "same_instant", anim)
        assert h.of(pose, "start") == []
        assert [e["event"] for e in h.of(anim)][:2] == ["request", "start"]
        # both requests are recorded first, in scenario order
        assert [e["action_id"] for e in h.events("request")] == [pose, anim]
        await h.at(5.0)
        assert h.problems() == []

    run(body)


def test_sequential_restores_one_by_one_start_then_cancel(
    make: Any, run: Any, profile: Profile
) -> None:
    async def body() -> None:
        h = make(prof=profile.with_control(same_instant="sequential"))
        pose, anim = _batch(h, "pose:right_arm;raised", "anim:right_arm;wave;1")
        start, cancel = h.of(pose, "start", "cancel")
        assert start["t"] == cancel["t"] == 0.0 and cancel["by"] == anim
        await h.at(5.0)
        assert h.problems() == []

    run(body)


def test_equal_priority_keeps_scenario_order_and_its_own_rule(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        wave, beckon = _batch(h, "anim:right_arm;wave;1", "anim:right_arm;beckon;1")
        assert h.of(wave, "start")
        end = h.outcome(beckon)
        assert (end["reason"], end["rule"]) == (wave, "equal_priority_holds")

    run(body)


def test_unrelated_requests_of_one_instant_all_start(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        ids = _batch(h, "facial:joy", "pose:left_arm;raised", "anim:head;nodding;1")
        assert all(h.of(aid, "start") for aid in ids)

    run(body)


def test_a_part_of_a_winning_exh_names_the_composite(make: Any, run: Any, tour: Any) -> None:
    async def body() -> None:
        h = make()
        exhibit = tour.exhibit_ids[0]
        looks, exh = _batch(h, "look:audience", f"exh:{exhibit}")
        end = h.outcome(looks)
        assert (end["reason"], end["by"]) == ("same_instant", exh)
        await h.at(10.0)
        assert h.problems() == []

    run(body)


def test_a_higher_running_holder_is_named_as_before(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        anim = h.req("anim:right_arm;wave;1")
        await h.at(0.5)
        pose, facial = _batch(h, "pose:right_arm;raised", "facial:joy")
        end = h.outcome(pose)
        assert (end["reason"], end["rule"]) == (anim, "higher_priority_holds")
        assert h.of(facial, "start")

    run(body)


def test_the_baseline_keeps_its_one_by_one_rule(profile: Profile, tour: Any) -> None:
    async def body() -> list[dict[str, Any]]:
        clock = LoopClock()
        clock.start()
        trace = Trace()
        b = BaselineController(profile, SimRobot(profile), clock=clock, trace=trace, tour=tour)
        b.activate()
        b.request_many(
            [Ask(parse_action(t, profile)) for t in ("pose:right_arm;raised", "facial:joy")]
            + [Ask(parse_action("anim:right_arm;wave;1", profile))]
        )
        await clock.sleep(5.0)
        return trace.events

    events = VirtualClock().run(body)
    cancel = [e for e in events if e["event"] == "cancel"]
    assert [(e["action"], e["by"]) for e in cancel] == [("pose:right_arm;raised", "a3")]
    assert not [e for e in events if e.get("reason") == "same_instant"]


def test_the_profile_option_is_validated(profile: Profile) -> None:
    from pydantic import ValidationError

    with pytest.raises(ValidationError):
        profile.with_control(same_instant="sometimes")
    assert profile.control.same_instant == "together"


def test_the_invariants_refuse_a_false_same_instant_claim(profile: Profile) -> None:
    common = {"agent": "right_arm", "resources": ["right_arm"], "source": "scenario"}
    events = [
        {"t": 0.0, "event": "request", "action_id": "a1", "priority": 3, **common},
        {"t": 0.0, "event": "start", "action_id": "a1", "priority": 3, "duration": 2.0, **common},
        {"t": 1.0, "event": "request", "action_id": "a2", "priority": 2, **common},
        {"t": 1.0, "event": "ignore", "action_id": "a2", "reason": "same_instant", "by": "a1"},
    ]
    assert any("same_instant" in p for p in check_trace(events, profile))
    events[2]["t"] = events[3]["t"] = 0.0
    assert check_trace(events, profile) == []
