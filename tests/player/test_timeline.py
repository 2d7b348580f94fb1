"""Cues: one per non-pause tag, times from the plan, lead only for long actions."""

from __future__ import annotations

import pytest

from mentorguide.clock import LoopClock
from mentorguide.language import parse
from mentorguide.player.speech import TimingModel
from mentorguide.player.timeline import Timeline, is_long_action
from mentorguide.profile import Profile


def test_cues_follow_tags_and_lead_applies_to_long_actions(profile: Profile) -> None:
    scenario = parse(
        "Hello <facial:joy> there, <pause:0.5> my <anim:right_arm;wave;1> friends.", profile
    )
    plan = TimingModel(LoopClock()).plan(scenario.utterance())
    timeline = Timeline.build(scenario, plan, lead=0.3)
    assert [c.tag.action.type for c in timeline] == ["facial", "anim"]
    facial, anim = timeline.cues
    times = plan.mark_times()
    assert facial.planned == times[facial.mark] and facial.lead == 0.0 and not facial.early
    assert anim.lead == 0.3 and anim.early
    assert anim.send_at == pytest.approx(times[anim.mark] - 0.3)
    assert timeline.early_cues == (anim,)


def test_without_a_plan_nothing_is_early(profile: Profile) -> None:
    scenario = parse("Hi <anim:right_arm;wave;1> you.", profile)
    timeline = Timeline.build(scenario, None, lead=1.0)
    assert timeline.cues[0].planned is None and not timeline.early_cues


def test_lead_never_sends_before_speech_start(profile: Profile) -> None:
    scenario = parse("<anim:right_arm;wave;1> Hi.", profile)
    plan = TimingModel(LoopClock()).plan(scenario.utterance())
    cue = Timeline.build(scenario, plan, lead=5.0).cues[0]
    assert cue.send_at == 0.0


def test_negative_lead_is_refused(profile: Profile) -> None:
    with pytest.raises(ValueError, match="lead"):
        Timeline.build(parse("Hi.", profile), None, lead=-0.1)


def test_long_actions_are_animations_and_exhibits(profile: Profile) -> None:
    tags = parse("<anim:head;nodding;1> <exh:x> <pose:head;up> <facial:joy> a", profile).tags
    assert [is_long_action(t.action) for t in tags if t.action.type != "exh"] == [
        True,
        False,
        False,
    ]
