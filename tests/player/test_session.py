"""One-call playing: play_text/run, systems by name, language detection."""

from __future__ import annotations

import pytest

from mentorguide.errors import ScenarioError
from mentorguide.player import available_systems, controller_factory, detect_language, run
from mentorguide.profile import Profile


def test_run_plays_text_in_virtual_time(profile: Profile) -> None:
    result = run(
        "Hello <anim:right_arm;wave;1> dear friends. <exh:mentor1_robot> Look here.",
        profile=profile,
    )
    assert not result.preempted and result.cues == 2
    assert result.trace.events[-1]["event"] == "done"
    assert result.summary.ignored == 0  # the bundled tour knows mentor1_robot


def test_same_seed_same_trace(profile: Profile) -> None:
    text = "<facial:joy> Hello there, this is a longer sentence to let defaults run. " * 3
    a = run(text, profile=profile, seed=3).trace.to_jsonl()
    b = run(text, profile=profile, seed=3).trace.to_jsonl()
    assert a == b


def test_strict_refuses_errors(profile: Profile) -> None:
    with pytest.raises(ScenarioError, match="lint"):
        run("Hello <facial:bogus_thing_x> there.", profile=profile, strict=True)
    result = run("Hello <facial:bogus_thing_x> there.", profile=profile)
    assert result.cues == 0


def test_systems_by_name() -> None:
    assert "multiagent" in available_systems()
    with pytest.raises(ValueError, match="expected one of"):
        controller_factory("nonesuch")


@pytest.mark.skipif("baseline" not in available_systems(), reason="baseline controller not built")
def test_baseline_system_plays(profile: Profile) -> None:
    result = run(
        "<facial:joy> <anim:right_arm;wave;1> Hello there.", profile=profile, system="baseline"
    )
    assert result.trace.events[-1]["event"] == "done" and result.cues == 2


def test_detect_language() -> None:
    assert detect_language("Перед вами экзоскелет, General Electric.") == "ru"
    assert detect_language("Hello there") == "en"
    assert detect_language("1234") == "en"
