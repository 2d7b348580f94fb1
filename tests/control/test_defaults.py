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
