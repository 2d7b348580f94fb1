"""SSML: escaped text, a mark at the white space before each tag's word, breaks for pauses."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from mentorguide.language import parse, utterance_to_ssml
from mentorguide.language.ssml import mark_position


def test_marks_sit_at_whitespace_and_text_is_escaped() -> None:
    s = parse("Fish & chips <facial:joy> are <b> good <anim:head;nodding;1>, yes")
    ssml = s.to_ssml()
    assert ssml.startswith('<speak xml:lang="en">') and ssml.endswith("</speak>")
    assert "Fish &amp; chips " in ssml
    assert '<mark name="t0"/>' in ssml and '<mark name="t1"/>' in ssml
    root = ET.fromstring(ssml)  # well-formed XML
    assert [m.get("name") for m in root.iter("mark")] == ["t0", "t1"]
    assert "".join(root.itertext()) == s.text


def test_a_mark_never_splits_a_word() -> None:
    s = parse("It gal<facial:joy>lops away")
    assert s.tags[0].offset == 6
    assert mark_position(s.text, 6) == 3
    assert '<mark name="t0"/>gallops' in s.to_ssml()


def test_pauses_become_breaks_in_tag_order() -> None:
    s = parse("One <pause:0.8><facial:sad>two")
    ssml = s.to_ssml("ru")
    assert 'xml:lang="ru"' in ssml
    assert ssml.index('<break time="800ms"/>') < ssml.index('<mark name="t1"/>')
    # from an Utterance (no tag order kept between marks and pauses) marks come first
    from_utterance = utterance_to_ssml(s.utterance("ru"))
    assert from_utterance == ssml.replace(
        '<break time="800ms"/><mark name="t1"/>', '<mark name="t1"/><break time="800ms"/>'
    )


def test_mark_position_at_edges() -> None:
    assert mark_position("word", 0) == 0
    assert mark_position("word", 4) == 4
    assert mark_position("two words", 4) == 4
    assert mark_position("two words", 99) == 9
