"""Word and mark placement shared by both speech engines."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from mentorguide.player.speech.plan import anchor_word, mark_insert_position, split_words


def test_words_skip_punctuation_and_keep_compounds() -> None:
    words = split_words('Hello, "MENTOR-1" — don\'t stop: 1.5 m!')
    assert [w.text for w in words] == ["Hello", "MENTOR-1", "don't", "stop", "1.5", "m"]
    text = "Привет, друзья."
    assert [w.text for w in split_words(text)] == ["Привет", "друзья"]


def test_anchor_is_the_word_that_ends_after_the_offset() -> None:
    text = "one two  three"
    words = split_words(text)
    assert anchor_word(words, 0) == 0
    assert anchor_word(words, 3) == 1  # the space before "two"
    assert anchor_word(words, 5) == 1  # inside "two": that word, never a split
    assert anchor_word(words, 8) == 2
    assert anchor_word(words, len(text)) is None


def test_insert_position_goes_before_an_opening_quote() -> None:
    text = 'He said "hello" twice'
    words = split_words(text)
    assert mark_insert_position(text, words, text.index("hello")) == text.index('"')
    assert mark_insert_position(text, words, text.index("ello")) == text.index('"')
    assert mark_insert_position(text, words, len(text)) == len(text)


@given(st.text(alphabet="ab .,\"'(—", max_size=40), st.integers(min_value=0, max_value=45))
def test_insert_position_is_never_inside_a_word(text: str, offset: int) -> None:
    words = split_words(text)
    at = mark_insert_position(text, words, min(offset, len(text)))
    assert 0 <= at <= len(text)
    assert not any(w.start < at < w.end for w in words)
