"""The baseline annotation format: exactly one emotion and one other action tag a sentence."""

from __future__ import annotations

from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.language import CODES, parse
from mentorguide.language.baseline import (
    baseline_sentences,
    check_baseline,
    emotion_tag_types,
    sentence_spans,
)
from mentorguide.profile import Profile
from mentorguide.tour import Corpus


def test_emotion_tags_are_the_emotion_tree(profile: Profile) -> None:
    assert emotion_tag_types(profile) == {"facial", "brows", "eyes"}


def test_sentences_end_at_full_stops_and_need_a_word() -> None:
    text = " Hi there. How are you?!  Fine… ... "
    assert [text[a:b] for a, b in sentence_spans(text)] == [
        "Hi there.", "How are you?!", "Fine…",
    ]  # fmt: skip


def test_every_corpus_baseline_file_follows_the_format(profile: Profile, corpus: Corpus) -> None:
    for exhibit in corpus.exhibits:
        assert exhibit.baseline is not None
        assert check_baseline(parse(exhibit.baseline, profile, corpus.tour), profile) == []


def test_each_offending_sentence_is_reported_at_its_first_word(profile: Profile) -> None:
    src = "Line one.\n<facial:joy> Hello there <facial:sad> <look:audience>! And more."
    found = [(d.code, d.line, d.col) for d in check_baseline(parse(src, profile), profile)]
    assert found == [
        ("baseline-emotion", 1, 1),
        ("baseline-action", 1, 1),
        ("baseline-emotion", 2, 14),
        ("baseline-emotion", 2, 56),
        ("baseline-action", 2, 56),
    ]
    assert all(CODES[code][0] == "error" for code, _, _ in found)


def test_tags_between_sentences_open_the_next(profile: Profile) -> None:
    s = parse("<facial:joy> <look:listener> One. <facial:sad> <turn:audience> Two.", profile)
    _first, second = baseline_sentences(s, profile)
    assert [t.canonical for t in second.emotions + second.actions] == [
        "<facial:sad>", "<turn:audience>",
    ]  # fmt: skip
    assert check_baseline(s, profile) == []


def test_pauses_do_not_count(profile: Profile) -> None:
    s = parse("<facial:joy> <pause:0.5> <look:listener> One.", profile)
    assert check_baseline(s, profile) == []


def test_lint_format_baseline_reports_and_exits_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "b.txt"
    path.write_text("<facial:joy> <look:listener> Fine. <facial:sad> Not fine.", "utf-8")
    assert main(["lint", str(path)]) == 0
    assert main(["lint", str(path), "--format", "baseline"]) == 1
    out = capsys.readouterr().out
    assert f"{path}:1:49: error[baseline-action]: sentence 'Not fine.' has 0 other" in out
    assert out.strip().endswith("3 valid tags, 1 error, 0 warnings")
