"""Numbers in tags are bounded (SPEC §2): out of bounds is dropped with an error, never run."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from mentorguide.language import parse
from mentorguide.language.actions import Look, Pause, Turn
from mentorguide.profile import Profile

OUT_OF_BOUNDS = [
    ("<pause:1e308>", "out-of-range"),
    ("<pause:1e6>", "out-of-range"),
    ("<pause:99999999999999999999>", "out-of-range"),
    ("<pause:99999999>", "out-of-range"),
    ("<pause:30.5>", "out-of-range"),
    ("<pause:0>", "out-of-range"),
    ("<pause:0.0000001>", "out-of-range"),  # renders as 0
    ("<pause:-1>", "out-of-range"),
    ("<pause:1e400>", "bad-param"),  # inf
    ("<pause:nan>", "bad-param"),
    ("<look:1e300,1e300,1e300>", "out-of-range"),
    ("<look:0,0,100.5>", "out-of-range"),
    ("<look:-101,0,1>", "out-of-range"),
    ("<look:nan,0,1>", "bad-param"),
    ("<turn:1e300>", "out-of-range"),
    ("<turn:360.5>", "out-of-range"),
    ("<turn:-720>", "out-of-range"),
    ("<turn:inf>", "bad-param"),
    ("<anim:head;nodding;99999999999999999999>", "out-of-range"),
    ("<anim:head;nodding;1e308>", "out-of-range"),
    ("<anim:head;nodding;11>", "out-of-range"),
    ("<anim:head;nodding;0>", "out-of-range"),
]


@pytest.mark.parametrize(("written", "code"), OUT_OF_BOUNDS)
@pytest.mark.parametrize("with_profile", [True, False])
def test_out_of_bounds_numbers_are_dropped(
    profile: Profile, written: str, code: str, with_profile: bool
) -> None:
    s = parse(f"Wait {written} here.", profile if with_profile else None)
    assert s.tags == ()
    assert [d.code for d in s.errors] == [code]
    assert s.text == "Wait  here."


@pytest.mark.parametrize(
    "written",
    ["<pause:30>", "<pause:0.1>", "<look:100,-100,0>", "<turn:360>", "<turn:-360>"],
)
def test_the_bounds_themselves_are_allowed(profile: Profile, written: str) -> None:
    s = parse(f"Go {written} on.", profile)
    assert not s.diagnostics
    assert s.tags[0].canonical == written


def test_a_long_pause_suggests_the_longest_allowed(profile: Profile) -> None:
    (d,) = parse("a <pause:1e6> b", profile).errors
    assert "at most 30 s" in d.message and d.fix == "<pause:30>"


def test_to_ssml_and_utterance_never_see_an_unbounded_pause(profile: Profile) -> None:
    # was: OverflowError in to_ssml (break of 1e308 s), 0.9 GB of silence in play --fast
    s = parse("One <pause:1e308> two <pause:1e6> three <pause:2> four.", profile)
    assert [p for _, p in s.utterance().pauses] == [2.0]
    assert s.to_ssml().count("<break") == 1


def test_the_action_models_refuse_out_of_bounds_values_too() -> None:
    for build in (
        lambda: Pause(seconds=1e308),
        lambda: Pause(seconds=0),
        lambda: Pause(seconds=float("inf")),
        lambda: Look(target="1e300,0,0"),
        lambda: Look(target="nan,0,0"),
        lambda: Turn(target="1e300"),
        lambda: Turn(target="nan"),
    ):
        with pytest.raises(ValidationError):
            build()
    assert Turn(target="audience").angle is None and Look(target="1,2,3").point == (1, 2, 3)


def test_a_huge_parameter_is_not_echoed_in_full(profile: Profile) -> None:
    # lint repeated a 1 MB parameter twice per diagnostic
    big = "x" * 60_000
    s = parse(f"Hi <facial:{big}> and <pause:{'9' * 60_000}> and <look:{big}", profile)
    assert len(s.errors) == 3
    for d in s.diagnostics:
        assert len(d.message) < 400 and (d.fix is None or len(d.fix) < 100)
        assert "characters)" in d.message  # says how long the quoted text was
