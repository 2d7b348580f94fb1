"""Look-alike text is never spoken silently (SPEC §2): NFKC inside tags, bidi controls out."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.language import parse
from mentorguide.language.repair import normalize_lookalikes
from mentorguide.profile import Profile


@pytest.mark.parametrize(
    "written",
    [
        "‹ｆａｃｉａｌ:joy>",  # the example
        "<ｆａｃｉａｌ:joy>",
        "<facial：joy>",
        "＜facial:joy＞",
        "〈facial:joy〉",
        "<\u3000facial:joy>",
        "<ｆａｃｉａｌ：ｊｏｙ>",
    ],
)
def test_a_look_alike_tag_is_read_as_ascii_with_a_warning(profile: Profile, written: str) -> None:
    # was: spoken, letters and all, with no diagnostic
    s = parse(f"Hello {written} there.", profile)
    assert [t.canonical for t in s.tags] == ["<facial:joy>"]
    assert s.text == "Hello  there."
    assert "look-alike" in [d.code for d in s.warnings]
    (d,) = [d for d in s.diagnostics if d.code == "look-alike"]
    assert d.line == 1 and d.col == 7 and written in d.message


def test_a_look_alike_tag_with_a_bad_name_is_dropped_not_spoken(profile: Profile) -> None:
    s = parse("Hi ‹ｆａｃｉａｌ:ｅｘｃｉｔｅｄ> there.", profile)
    assert s.tags == () and s.text == "Hi  there."
    assert {d.code for d in s.diagnostics} == {"look-alike", "unknown-name"}


def test_text_that_does_not_look_like_a_tag_is_left_alone(profile: Profile) -> None:
    for text in ("He said ‹hello› to us.", "ｆｕｌｌ ｗｉｄｔｈ prose: fine", "5 ＜ 7: true"):
        s = parse(text, profile)
        assert s.text == text and not s.diagnostics


@pytest.mark.parametrize(
    "control",
    ["\u202a", "\u202b", "\u202c", "\u202d", "\u202e", "\u2066", "\u2067", "\u2068", "\u2069"],
)
def test_bidi_controls_are_removed_from_speech_with_a_warning(
    profile: Profile, control: str
) -> None:
    s = parse(f"Hello {control}world <facial:joy> now.\nNext {control}{control}line.", profile)
    assert control not in s.text
    assert s.text == "Hello world  now.\nNext line."
    warnings = [d for d in s.diagnostics if d.code == "bidi-control"]
    assert [(d.line, d.col) for d in warnings] == [(1, 7), (2, 6)]
    assert (
        f"U+{ord(control):04X}" in warnings[0].message and "2 bidirectional" in warnings[1].message
    )
    (tag,) = s.tags
    assert s.text[tag.offset :].startswith(" now")  # offsets count the spoken text


def test_an_rtl_override_inside_a_tag_no_longer_hides_it(profile: Profile) -> None:
    # was: "<\u202efacial:joy>" was not a tag, so it was spoken with no diagnostic
    source = "x <\u202efacial:joy> y"
    s = parse(source, profile)
    assert [t.canonical for t in s.tags] == ["<facial:joy>"]
    assert s.text == "x  y"
    assert s.spans == ((2, 15),) and source[2:15] == "<\u202efacial:joy>"
    assert [d.code for d in s.diagnostics] == ["bidi-control"]


def test_columns_after_removed_controls_are_those_of_the_source(profile: Profile) -> None:
    source = "\u202e\u202eab <facial:excited> c"
    s = parse(source, profile)
    (err,) = s.errors
    assert source[err.col - 1 :].startswith("excited")


_odd = st.text(
    alphabet=st.sampled_from(
        list("<>:;_ az\n\t") + list("‹›＜＞：；ｆａｃｉｌ\u3000ﬁ㎏①") + ["\u202e", "\u2066"]
    ),
    max_size=60,
)


@settings(max_examples=300, deadline=None)
@given(_odd)
def test_normalising_look_alikes_keeps_every_offset(text: str) -> None:
    scan, spans = normalize_lookalikes(text)
    assert len(scan) == len(text)
    changed = [i for i, (a, b) in enumerate(zip(text, scan, strict=True)) if a != b]
    assert all(any(s <= i < e for s, e in spans) for i in changed)  # only inside spans
    for s, _ in spans:
        assert scan[s] == "<"


@settings(max_examples=300, deadline=None)
@given(_odd)
def test_bidi_controls_never_reach_speech(text: str) -> None:
    spoken = parse(text).text
    assert not any(c in spoken for c in "\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
