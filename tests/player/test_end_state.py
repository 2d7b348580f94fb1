"""After ``done`` no agent is left in a non-safe state (SPEC §5): face neutral, torso to
the audience, head and limbs neutral, whatever the scenario ended with."""

from __future__ import annotations

import pytest

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control.commands import wrap_deg
from mentorguide.language import parse
from mentorguide.player.session import play_on
from mentorguide.profile import Profile
from mentorguide.tour import Corpus

SYSTEMS = ("multiagent", "baseline")


def _end_state(text: str, profile: Profile, corpus: Corpus, system: str) -> SimRobot:
    robot = SimRobot(profile)

    async def main() -> None:
        scenario = parse(text, profile, corpus.tour)
        await play_on(
            robot, scenario, profile=profile, tour=corpus.tour, system=system, clock=LoopClock()
        )

    VirtualClock().run(main())
    return robot


def _assert_safe(robot: SimRobot, corpus: Corpus) -> None:
    st = robot.state
    assert (st.expression, st.brows, st.eyes) == ("neutral", "neutral", "neutral")
    audience = corpus.tour.bearing_deg(corpus.tour.audience_centre)
    assert wrap_deg(st.torso_deg - audience) == pytest.approx(0.0, abs=1e-6)
    assert {leaf: st.poses.get(leaf) for leaf in ("head", "right_arm", "left_arm")} == {
        "head": "neutral",
        "right_arm": "neutral",
        "left_arm": "neutral",
    }
    assert not st.animating and not st.partial and not st.pointing


@pytest.mark.parametrize("system", SYSTEMS)
def test_a_scenario_ending_sad_and_turned_ends_safe(
    system: str, profile: Profile, corpus: Corpus
) -> None:
    """Issue 10: after done the face was still 'sad' and the torso at -56.8°."""
    text = "Look <turn:-56.8> over there. <brows:up> <eyes:dim> <facial:sad> So sad."
    _assert_safe(_end_state(text, profile, corpus, system), corpus)


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize("exhibit", ["soft_gripper", "3d_printer_lab", "quadruped_robot"])
def test_corpus_scenarios_end_in_the_safe_state(
    exhibit: str, system: str, profile: Profile, corpus: Corpus
) -> None:
    item = corpus.get(exhibit)
    text = item.baseline if system == "baseline" else item.scenario
    assert text is not None
    _assert_safe(_end_state(text, profile, corpus, system), corpus)
