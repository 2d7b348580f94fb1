"""Defaults and background behaviour (SPEC §5) on the MENTOR-1 profile, in virtual time."""

from __future__ import annotations

import itertools
from typing import Any

import pytest


def _starts(h: Any, agent: str, source: str) -> list[dict[str, Any]]:
    starts: list[dict[str, Any]] = h.events("start", agent=agent, source=source)
    return starts


def test_each_agent_starts_its_default_after_its_quiet_delay(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(10.5)
        first = {
            agent: _starts(h, agent, "default")[0]["t"]
            for agent in ("head", "carriage", "emotion", "right_arm", "left_arm")
        }
        assert first == {
            "head": pytest.approx(3.0),
            "emotion": pytest.approx(5.0),
            "carriage": pytest.approx(6.0),
            "right_arm": pytest.approx(10.0),
            "left_arm": pytest.approx(10.0),
        }
        assert all(e["priority"] == 0 for e in h.events("start", source="default"))

    run(body)


def test_quiet_period_counts_from_the_last_action_in_the_subtree(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(8.0)
        h.req("anim:both_arms;clap;1")  # 1.8 s: ends at 9.8, covers both arms
        await h.at(20.5)
        assert _starts(h, "right_arm", "default")[0]["t"] == pytest.approx(19.8)

    run(body)


def test_default_already_in_place_is_not_resent(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(17.5)  # right arm: neutral at 10 s, quiet again from 11 s; next would be 21 s
        await h.at(24.0)
        assert len(_starts(h, "right_arm", "default")) == 1
        assert len(_starts(h, "carriage", "default")) == 1

    run(body)


def test_eye_contact_shifts_to_another_listener_each_activation(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(20.0)
        looks = _starts(h, "head", "default")
        assert len(looks) >= 4
        assert all(e["action"] == "look:listener" and e["duration"] == 0.5 for e in looks)
        targets = [entry.command.target for entry in h.robot.log if entry.command.agent == "head"]
        assert all(a != b for a, b in itertools.pairwise(targets))

    run(body)


def test_background_plays_after_background_delay_in_default(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(40.0)
        # left arm: default at 10 s (1 s move), background 18 s later
        (first, *_) = _starts(h, "left_arm", "background")
        assert first["t"] == pytest.approx(29.0)
        assert first["priority"] == 1
        assert first["action"] in ("pose:left_arm;attention", "anim:left_arm;scratch_myself;1")
        (right, *_) = _starts(h, "right_arm", "background")
        assert right["t"] == pytest.approx(36.0)

    run(body)


def test_background_choice_is_seeded(make: Any, run: Any) -> None:
    def choices(seed: int) -> list[str]:
        async def body() -> list[str]:
            h = make(seed=seed)
            await h.at(200.0)
            return [e["action"] for e in h.events("start", source="background")]

        result: list[str] = run(body)
        return result

    assert choices(3) == choices(3)
    assert len({tuple(choices(s)) for s in range(6)}) > 1


def test_scenario_action_preempts_background_at_once(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make()
        await h.at(29.5)
        (bg,) = _starts(h, "left_arm", "background")
        wave = h.req("anim:left_arm;wave;1")
        assert h.outcome(bg["action_id"])["by"] == wave
        assert h.problems() == []

    run(body)


def test_no_defaults_before_activation(make: Any, run: Any) -> None:
    async def body() -> None:
        h = make(activate=False)
        await h.at(30.0)
        assert h.trace.events == []
        ignored = h.req("facial:joy")
        assert h.outcome(ignored)["reason"] == "stopped"

    run(body)


def test_defaults_quiet_period_counts_the_subtree(make: Any, run: Any) -> None:
    """emotion's default waits for quiet on brows and eyes (its subtree)."""

    async def body() -> None:
        h = make()
        await h.at(4.0)
        h.req("brows:up")  # 0.3 s: ends at 4.3
        await h.at(10.0)
        (first, *_) = h.events("start", agent="emotion", source="default")
        assert first["t"] == pytest.approx(9.3)

    run(body)


def test_defaults_quiet_period_counts_ancestors(make: Any, run: Any) -> None:
    """An action of head_and_arms (grandparent of the arms, parent of the head) holds
    their resources: their quiet periods restart when it ends."""

    async def body() -> None:
        h = make()
        await h.at(2.0)
        h.req("anim:head_and_arms;bow;1")  # 2.5 s: ends at 4.5
        await h.at(16.0)
        (head, *_) = h.events("start", agent="head", source="default")
        assert head["t"] == pytest.approx(7.5)
        for arm in ("right_arm", "left_arm"):
            (first, *_) = h.events("start", agent=arm, source="default")
            assert first["t"] == pytest.approx(14.5)

    run(body)


def test_defaults_quiet_period_ignores_unrelated_agents(make: Any, run: Any) -> None:
    """A gesture of the right arm does not postpone the left arm's, head's or carriage's
    default (they share no resource)."""

    async def body() -> None:
        h = make()
        await h.at(1.0)
        h.req("anim:right_arm;count_on_fingers;2")  # 6 s: ends at 7
        await h.at(12.0)
        first = {
            agent: h.events("start", agent=agent, source="default")[0]["t"]
            for agent in ("left_arm", "head", "carriage", "emotion")
        }
        assert first == {"left_arm": 10.0, "head": 3.0, "carriage": 6.0, "emotion": 5.0}
        assert not h.events("start", agent="right_arm", source="default")

    run(body)


def test_defaults_background_needs_the_agent_in_default(make: Any, run: Any) -> None:
    """Background comes ``background_delay`` after the default is in place; a scenario
    action in between restarts the whole chain (quiet period, default, then background)."""

    async def body() -> None:
        h = make()
        await h.at(20.0)
        h.req("pose:left_arm;raised")  # 1 s: left arm quiet from 21 s
        await h.at(60.0)
        (default2,) = [
            e for e in h.events("start", agent="left_arm", source="default") if e["t"] > 20
        ]
        assert default2["t"] == pytest.approx(31.0)
        (bg, *_) = h.events("start", agent="left_arm", source="background")
        assert bg["t"] == pytest.approx(50.0)  # default in place at 32 s, + 18 s
        assert h.problems() == []

    run(body)


def test_defaults_exh_restarts_only_the_quiet_periods_of_what_it_uses(make: Any, run: Any) -> None:
    """The android is every limb's ancestor, but its exh holds only carriage, head and
    one arm (SPEC §3): the arm it does not use keeps its quiet period (docs/control.md)."""

    async def body() -> None:
        h = make()
        await h.at(8.0)
        exh = h.req("exh:soft_gripper")  # right arm points until 10.5 s
        await h.at(21.0)
        (left, *_) = h.events("start", agent="left_arm", source="default")
        assert left["t"] == pytest.approx(10.0)
        end = h.outcome(exh)["t"]
        (right, *_) = h.events("start", agent="right_arm", source="default")
        assert right["t"] == pytest.approx(end + 10.0)

    run(body)


def test_profile_derived_is_kept_per_profile_object_while_it_lives(profile: Any) -> None:
    import gc

    from mentorguide.control import forest as forest_module
    from mentorguide.control.defaults import _parsed_defaults
    from mentorguide.control.forest import profile_derived

    first = profile_derived(profile, _parsed_defaults)
    assert profile_derived(profile, _parsed_defaults) is first

    def build(p: Any) -> list[str]:
        return [a.name for a in p.agents]

    copy = profile.model_copy()  # equal, but another object: worked out again
    names = profile_derived(copy, build)
    assert profile_derived(copy, build) is names
    assert profile_derived(profile, build) is not names
    key = (id(copy), build)
    del copy
    gc.collect()
    assert key not in forest_module._DERIVED


def test_a_dispatcher_is_freed_without_the_collector(make: Any, run: Any) -> None:
    """The forest and its defaults form no reference cycle: a played dispatcher goes when
    its last reference does (the collector never has to walk a play's objects)."""
    import gc
    import weakref

    refs: list[weakref.ref[Any]] = []

    async def body() -> None:
        h = make()
        await h.at(12.5)  # defaults ran on every agent
        h.req("anim:right_arm;wave;1")
        await h.at(16.0)
        await h.dispatcher.stop()
        refs.extend(weakref.ref(o) for o in (h.dispatcher.forest, h.dispatcher.defaults))

    enabled = gc.isenabled()
    gc.disable()
    try:
        run(body)
        assert [ref() for ref in refs] == [None, None]
    finally:
        if enabled:
            gc.enable()


def test_a_dropped_dispatcher_leaves_its_pending_defaults_silent(make: Any, run: Any) -> None:
    """Default timers left pending when a dispatcher is dropped unstopped find no forest
    (it is held weakly) and do nothing, without an error."""
    import asyncio

    errors: list[dict[str, Any]] = []

    async def body() -> None:
        asyncio.get_running_loop().set_exception_handler(lambda _, ctx: errors.append(ctx))
        h = make()
        clock = h.clock
        del h  # the dispatcher goes with it; its default timers are still queued
        await clock.sleep_until(12.0)

    run(body)
    assert errors == []
