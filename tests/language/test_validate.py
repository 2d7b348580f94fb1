"""Validation and repair against the MENTOR-1 profile and the corpus tour (SPEC §2)."""

from __future__ import annotations

import pytest

from mentorguide.language import parse
from mentorguide.profile import Profile
from mentorguide.tour import Corpus


def _one(text: str, profile: Profile, corpus: Corpus | None = None) -> tuple[str, set[str]]:
    s = parse(text, profile, corpus.tour if corpus else None)
    assert not s.has_errors, s.diagnostics
    (tag,) = s.tags
    return tag.canonical, {d.code for d in s.diagnostics}


@pytest.mark.parametrize(
    ("written", "canonical", "code"),
    [
        ("<anim:head;noding;2>", "<anim:head;nodding;2>", "near-miss"),
        ("<pose:right_hand;raised>", "<pose:right_arm;raised>", "synonym"),
        ("<anim:both_hands;clap;1>", "<anim:both_arms;clap;1>", "synonym"),
        ("<anim:right_hnad;wave;1>", "<anim:right_arm;wave;1>", "synonym"),
        ("<anim:head;nodding>", "<anim:head;nodding;1>", "default-param"),
        ("<anim:head;nodding;>", "<anim:head;nodding;1>", "default-param"),
        ("<FACIAL:JOY>", "<facial:joy>", "case"),
        ("< facial : joy >", "<facial:joy>", "whitespace"),
        ("<pose:right arm;on heart>", "<pose:right_arm;on_heart>", "whitespace"),
        ("<facail:joy>", "<facial:joy>", "near-miss"),
        ("<emotion:joy>", "<facial:joy>", "synonym"),
        ("<facial:suprise>", "<facial:surprise>", "near-miss"),
        ("<brows:frwn>", "<brows:frown>", "near-miss"),
        ("<pose:head;nodding>", "<anim:head;nodding;1>", "type-swap"),
        ("<anim:both_arms;akimbo;1>", "<pose:both_arms;akimbo>", "type-swap"),
        ("<facial:joy;2>", "<facial:joy>", "extra-param"),
        ("<look:audiance>", "<look:audience>", "near-miss"),
        ("<look:1.50, 0, 2>", "<look:1.5,0,2>", "whitespace"),
        ("<look:1.50,0,2>", "<look:1.5,0,2>", "number-format"),
        ("<pause:0.50>", "<pause:0.5>", "number-format"),
        ("<turn:+25>", "<turn:25>", "number-format"),
        ("<anim:head;nodding;2.0>", "<anim:head;nodding;2>", "number-format"),
        ("**<facial:joy>**", "<facial:joy>", "wrapper"),
        ("`<facial:joy>`", "<facial:joy>", "wrapper"),
        ("\\textbf{<facial:joy>}", "<facial:joy>", "wrapper"),
        (
            "(*@\\textbf{<pose:head\\_and\\_arms;proud>}@*)",
            "<pose:head_and_arms;proud>",
            "latex-escape",
        ),
    ],
)
def test_repairs_warn_and_say_what_the_tag_became(
    profile: Profile, written: str, canonical: str, code: str
) -> None:
    s = parse(f"Text {written} more", profile)
    assert not s.has_errors, s.diagnostics
    (tag,) = s.tags
    assert tag.canonical == canonical
    assert tag.raw == written
    assert code in {d.code for d in s.warnings}
    assert all(d.severity == "warning" and d.fix == canonical for d in s.diagnostics)
    assert all(canonical in d.message for d in s.diagnostics)
    assert s.text == "Text  more"


@pytest.mark.parametrize(
    ("written", "code"),
    [
        ("<facial:excited>", "unknown-name"),
        ("<dance:wild>", "unknown-type"),
        ("<anim:tail;wag;1>", "unknown-agent"),
        ("<anim:head;wave;1>", "unknown-name"),
        ("<anim:head;nodding;0>", "out-of-range"),
        ("<anim:head;nodding;11>", "out-of-range"),
        ("<anim:head;nodding;two>", "bad-param"),
        ("<anim:head;nodding;1.5>", "bad-param"),
        ("<pause:-1>", "out-of-range"),
        ("<pause:soon>", "bad-param"),
        ("<pause:nan>", "bad-param"),
        ("<facial>", "missing-param"),
        ("<facial:>", "missing-param"),
        ("<pose:head>", "missing-param"),
        ("<look:1,2>", "bad-param"),
        ("<turn:listener>", "bad-param"),
        ("<facial joy>", "syntax"),
        ("<:joy>", "syntax"),
    ],
)
def test_bad_tags_are_dropped_with_an_error(profile: Profile, written: str, code: str) -> None:
    s = parse(f"Text {written} more", profile)
    assert s.tags == ()
    (err,) = s.errors
    assert err.code == code, err
    assert "dropped" in err.message and written in err.message
    assert s.text == "Text  more"


def test_exhibits_are_checked_against_the_tour(profile: Profile, corpus: Corpus) -> None:
    tour = corpus.tour
    assert _one("<exh:soft_gripper>", profile, corpus)[0] == "<exh:soft_gripper>"
    assert _one("<exh:soft_griper>", profile, corpus) == ("<exh:soft_gripper>", {"near-miss"})
    assert _one("<look:exoskeletn>", profile, corpus) == ("<look:exoskeleton>", {"near-miss"})
    assert _one("<turn:3d_printer_lab>", profile, corpus)[0] == "<turn:3d_printer_lab>"
    for text in ("<exh:coffee_machine>", "<look:coffee_machine>", "<turn:coffee_machine>"):
        s = parse(text, profile, tour)
        assert s.tags == () and s.errors[0].code == "unknown-exhibit", text
    # without a tour any id-like exhibit is accepted (syntax only)
    assert parse("<exh:coffee_machine>", profile).tags[0].canonical == "<exh:coffee_machine>"


def test_look_and_turn_targets(profile: Profile) -> None:
    assert _one("<look:listener>", profile)[0] == "<look:listener>"
    assert _one("<look:1,-2.5,1.6>", profile)[0] == "<look:1,-2.5,1.6>"
    assert _one("<turn:-20>", profile)[0] == "<turn:-20>"
    assert _one("<turn:audience>", profile)[0] == "<turn:audience>"
    s = parse("<look:1,2,3>", profile)
    assert s.tags[0].action.point == (1.0, 2.0, 3.0)  # type: ignore[union-attr]


def test_without_a_profile_only_syntax_is_checked() -> None:
    s = parse("<facial:excited> <anim:tail;wag;2> <pose:x;y> <dance:wild> <anim:head;nod;20>")
    assert [t.canonical for t in s.tags] == ["<facial:excited>", "<anim:tail;wag;2>", "<pose:x;y>"]
    assert [d.code for d in s.errors] == ["unknown-type", "out-of-range"]


def test_ties_between_near_misses_are_not_guessed(profile: Profile) -> None:
    s = parse("<facial:sld>", profile)  # one edit from both 'sad' and 'sly'
    assert s.tags == () and s.errors[0].code == "unknown-name"
    assert parse("<eyes:cod>", profile).tags[0].canonical == "<eyes:cold>"
    assert parse("<anim:left_arm;wav;1>", profile).tags[0].canonical == "<anim:left_arm;wave;1>"


def test_an_error_points_at_the_bad_parameter(profile: Profile) -> None:
    s = parse("ab <anim:head;nodding;12>", profile)
    (err,) = s.errors
    assert (err.line, err.col) == (1, 4 + len("<anim:head;nodding;"))


def test_an_unknown_name_says_which_agent_has_it(profile: Profile) -> None:
    (err,) = parse("<anim:head;wave;1>", profile).errors
    assert "'wave' belongs to right_arm, left_arm" in err.message
    (err,) = parse("<pose:head;sleepy>", profile).errors
    assert "known: neutral, tilt_left" in err.message


@pytest.mark.parametrize(
    ("written", "fix"),
    [
        ("<anim:head;wave;2>", "<anim:right_arm;wave;2>"),
        ("<pose:head;open_arms>", "<pose:both_arms;open_arms>"),
        ("<anim:head;nodding;12>", "<anim:head;nodding;10>"),
        ("<anim:head;nodding;0>", "<anim:head;nodding;1>"),
        ("<turn:listener>", "<look:listener>"),
    ],
)
def test_some_errors_suggest_a_fix(profile: Profile, written: str, fix: str) -> None:
    (err,) = parse(written, profile).errors
    assert err.fix == fix
    assert parse(fix, profile).diagnostics == ()
