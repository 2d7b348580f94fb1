"""The scanner and Scenario: spoken text, offsets, positions, unclosed tags, render."""

from __future__ import annotations

import pytest

from mentorguide.errors import ScenarioError
from mentorguide.language import Anim, Facial, Pause, Pose, parse, parse_action
from mentorguide.profile import Profile


def test_spoken_text_is_source_without_tags() -> None:
    s = parse("Hello <facial:joy> world <anim:head;nodding;1>!")
    assert s.text == "Hello  world !"
    assert [t.canonical for t in s.tags] == ["<facial:joy>", "<anim:head;nodding;1>"]
    assert s.diagnostics == ()


def test_offset_is_the_character_after_the_tag() -> None:
    s = parse("Hello <facial:joy>world and<pause:0.5> more")
    assert s.text[s.tags[0].offset :].startswith("world")
    assert s.text[s.tags[1].offset :] == " more"
    assert [t.index for t in s.tags] == [0, 1]


def test_line_and_col_are_one_based_in_the_source() -> None:
    s = parse("first line\nsecond <facial:sad> x\n  <eyes:warm>")
    assert [(t.line, t.col) for t in s.tags] == [(2, 8), (3, 3)]
    assert [t.raw for t in s.tags] == ["<facial:sad>", "<eyes:warm>"]


def test_cyrillic_text_with_tags(profile: Profile) -> None:
    s = parse("Привет, <facial:joy> друзья! <anim:head;nodding;1> Смотрите.", profile)
    assert s.text == "Привет,  друзья!  Смотрите."
    assert s.diagnostics == ()
    assert s.tags[0].col == 9  # characters, not UTF-8 bytes


def test_a_less_than_sign_in_prose_is_not_a_tag() -> None:
    s = parse("3 < 5 and x <- y, <3")
    assert s.text == "3 < 5 and x <- y, <3"
    assert s.tags == () and s.diagnostics == ()


def test_unclosed_tag_runs_to_end_of_line() -> None:
    s = parse("Hello <facial:joy and more\nnext line <eyes:warm>")
    assert s.text == "Hello \nnext line "
    assert [t.canonical for t in s.tags] == ["<eyes:warm>"]
    (err,) = s.errors
    assert err.code == "unclosed-tag" and (err.line, err.col) == (1, 7)
    assert "end of the line" in err.message


def test_unclosed_tag_runs_to_next_tag() -> None:
    s = parse("Hello <facial:joy <eyes:warm> world")
    assert s.text == "Hello  world"
    assert [t.canonical for t in s.tags] == ["<eyes:warm>"]
    assert s.errors[0].code == "unclosed-tag" and "next '<'" in s.errors[0].message


def test_dropped_tag_is_kept_out_of_speech(profile: Profile) -> None:
    s = parse("A <facial:excited> B", profile)
    assert s.text == "A  B"
    assert s.tags == ()
    assert s.has_errors and s.errors[0].code == "unknown-name"
    assert s.spans == ((2, 18),)


@pytest.mark.parametrize(
    ("source", "spoken", "dropped_col"),
    [
        ("Hi <<:>facial", "Hi facial", 5),  # found by test_render_is_a_fixed_point
        ("a < <:>b", "a  b", 5),
        ("a <<:><:>b", "a b", 4),  # the warning at the first tag dropped
        ("<<facial:joy><<:>b", "<b", 15),  # the tag at 1 keeps the first '<' apart
        ("\uff1c<:>facial\uff1a", "facial\uff1a", 2),  # a look-alike '<': one in a tag
        ("\uff1cfacial<facial>\uff1a", "facial\uff1a", 8),  # ＜facial：, a look-alike tag
    ],
)
def test_a_less_than_joined_to_text_by_a_drop_is_not_spoken(
    source: str, spoken: str, dropped_col: int
) -> None:
    # the '<' before a dropped tag would start a tag with the text after it, and no render
    # could write it as text: left out with a warning at the dropped tag, not lost on re-read
    s = parse(source)
    assert s.text == spoken
    # the stray '<' is a span of its own: the spoken text stays the source minus its spans
    kept = [
        source[a:b]
        for a, b in zip(
            [0, *(e for _, e in s.spans)], [*(b for b, _ in s.spans), len(source)], strict=True
        )
    ]
    assert "".join(kept) == spoken
    (warning,) = s.warnings
    assert warning.code == "stray-bracket" and warning.col == dropped_col
    again = parse(s.render())
    assert again.text == spoken and again.render() == s.render() and not again.has_errors


def test_a_less_than_before_a_drop_and_no_letter_stays_spoken() -> None:
    s = parse("a<<:> 3 <:>")
    assert s.text == "a< 3 " and s.warnings == ()


def test_doubled_angle_brackets_are_a_wrapper() -> None:
    s = parse("Hi <<facial:joy>> there")
    assert s.text == "Hi  there" and [t.canonical for t in s.tags] == ["<facial:joy>"]
    assert [w.code for w in s.warnings] == ["wrapper"] and s.spans == ((3, 17),)


def test_render_is_canonical() -> None:
    s = parse("**<FACIAL:Joy>** Hi <anim: head ; nodding> there")
    assert s.render() == "<facial:joy> Hi <anim:head;nodding;1> there"
    assert parse(s.render()).render() == s.render()


def test_utterance_has_marks_and_pauses() -> None:
    s = parse("<facial:joy>One <pause:1.5>two <look:audience>three")
    u = s.utterance("ru")
    assert u.text == s.text and u.language == "ru"
    assert [(m.name, m.offset) for m in u.marks] == [("t0", 0), ("t2", 8)]
    assert u.pauses == ((4, 1.5),)


def test_parse_action_with_or_without_brackets(profile: Profile) -> None:
    assert parse_action("pose:right_arm;neutral", profile) == Pose(
        agent="right_arm", name="neutral"
    )
    assert parse_action("<anim:head;nodding;2>") == Anim(agent="head", name="nodding", times=2)
    assert parse_action(" facial:joy ", profile) == Facial(emotion="joy")
    assert parse_action("pause:0.5") == Pause(seconds=0.5)


@pytest.mark.parametrize(
    "text", ["facial:excited", "", "facial:joy> <eyes:warm", "hello", "anim:head;nodding;0"]
)
def test_parse_action_rejects_anything_but_one_valid_tag(profile: Profile, text: str) -> None:
    with pytest.raises(ScenarioError, match="write one tag"):
        parse_action(text, profile)


@pytest.mark.parametrize(
    ("text", "spoken", "error"),
    [
        ("<", "<", None),  # a lone bracket is text
        (">", ">", None),
        ("<>", "<>", None),
        ("<\\>", "<\\>", None),
        ("<:>", "", "syntax"),  # looks like a tag: kept out of speech, an error says why
        ("<a", "", "unclosed-tag"),
        ("<a:", "", "unclosed-tag"),
        ("<a:;;;>", "", "unknown-type"),
        ("<a:b\\>", "", "unknown-type"),
        ("<<<a:b>>>", "<>", "unknown-type"),  # one pair of doubled brackets is a wrapper
        ("\x00<x:\ud800>", "\x00", "unknown-type"),
    ],
)
def test_parse_never_raises_on_odd_input(text: str, spoken: str, error: str | None) -> None:
    s = parse(text)
    assert s.text == spoken
    assert s.tags == ()
    codes = [d.code for d in s.diagnostics if d.severity == "error"]
    assert codes == ([error] if error else [])
    for d in s.diagnostics:  # every diagnostic points inside the input
        assert d.line == 1 and 1 <= d.col <= len(text)


def test_every_code_is_documented_with_its_severity(profile: Profile) -> None:
    from mentorguide.language import CODES

    bag = (
        "**<FACIAL:joy>** <anim:right_hand;wave> <pose:head;nodding> < eyes : warm > "
        "<facail:joy;2> <pose:head\\_and\\_arms;proud> <dance:x> <anim:tail;w;1> "
        "<facial:zzz> <pause:-1> <pause:x> <facial> <facial joy> <look:1.0,2,3> <exh:x>\n"
        "<facial:joy"
    )
    s = parse(bag, profile)
    seen = {d.code for d in s.diagnostics}
    assert len(seen) >= 14
    for d in s.diagnostics:
        assert d.code in CODES, d
        assert CODES[d.code][0] == d.severity, d


def test_spans_read_like_a_tuple_of_pairs() -> None:
    """Spans are stored flat (issue 15: memory) but compare, index, slice and hash like
    the tuple of pairs they were."""
    from mentorguide.language.parser import Spans

    s = parse("a <facial:joy> b <eyes:warm> c")
    pairs = ((2, 14), (17, 28))
    assert isinstance(s.spans, Spans)
    assert s.spans == pairs and tuple(s.spans) == pairs and list(s.spans) == list(pairs)
    assert s.spans[0] == (2, 14) and s.spans[-1] == (17, 28) and s.spans[1:] == pairs[1:]
    assert len(s.spans) == 2 and hash(s.spans) == hash(pairs) and repr(s.spans) == repr(pairs)
    assert Spans(pairs) == s.spans and s.spans != ((2, 14),)
    with pytest.raises(IndexError):
        s.spans[2]


def test_tags_read_like_a_tuple_of_tags() -> None:
    """Tags are stored compact (issue 15: memory) but read, compare, hash, pickle and
    copy like the tuple of Tag they were."""
    import copy
    import pickle

    from mentorguide.language.parser import Tag, Tags

    s = parse("a <facial:joy> b <eyes:warm> c <facial:joy>\nd <pause:1>")
    as_tuple = tuple(s.tags)
    assert isinstance(s.tags, Tags) and len(s.tags) == len(as_tuple) == 4
    assert all(isinstance(t, Tag) for t in as_tuple)
    assert [t.index for t in s.tags] == [0, 1, 2, 3]
    assert [(t.offset, t.line, t.col) for t in s.tags] == [
        (2, 1, 3),
        (5, 1, 18),
        (8, 1, 32),
        (11, 2, 3),
    ]
    assert s.tags[0].raw == "<facial:joy>" and s.tags[-1].canonical == "<pause:1>"
    assert s.tags[0].action is s.tags[2].action  # one action object per reading, shared
    assert s.tags == as_tuple and as_tuple == s.tags and s.tags == list(as_tuple)
    assert s.tags != as_tuple[:3] and s.tags != () and parse("no tags").tags == ()
    assert s.tags[1:3] == as_tuple[1:3] and s.tags[::-1] == as_tuple[::-1]
    assert s.tags[-4] == as_tuple[0] and s.tags.index(as_tuple[2]) == 2
    assert as_tuple[1] in s.tags and s.tags.count(as_tuple[0]) == 1
    assert hash(s.tags) == hash(as_tuple) and repr(s.tags) == repr(as_tuple)
    assert s.tags + as_tuple[:1] == (*as_tuple, as_tuple[0])
    assert as_tuple[:1] + s.tags == (as_tuple[0], *as_tuple)
    assert Tags(as_tuple) == s.tags and Tags() == () and not Tags()
    for copied in (pickle.loads(pickle.dumps(s)).tags, copy.copy(s.tags), copy.deepcopy(s.tags)):
        assert isinstance(copied, Tags) and copied == s.tags
    with pytest.raises(IndexError):
        s.tags[4]
    with pytest.raises(IndexError):
        s.tags[-5]
    with pytest.raises(ValueError, match="numbered"):
        Tags(as_tuple[1:])
