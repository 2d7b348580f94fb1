"""Every corpus scenario and baseline lints to what its expected.toml says; so does the paper's listing."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mentorguide.language import parse
from mentorguide.profile import Profile
from mentorguide.tour import Corpus, CorpusExhibit

PAPER = Path(__file__).resolve().parents[3] / "shared" / "paper" / "000_8b1df26e8d4c5b21.txt"


def _narrative_chars(text: str) -> int:
    return len(re.sub(r"\s+", " ", text).strip())


def _exhibits(corpus: Corpus) -> list[CorpusExhibit]:
    return [e for e in corpus.exhibits if e.scenario is not None and e.expected is not None]


def test_corpus_has_scenarios_with_mistakes(corpus: Corpus) -> None:
    exhibits = _exhibits(corpus)
    assert len(exhibits) >= 5
    kinds = {m.kind for e in exhibits for m in e.expected.mistakes}  # type: ignore[union-attr]
    assert kinds == {"repair", "drop"}


def test_scenarios_lint_as_expected(profile: Profile, corpus: Corpus) -> None:
    for e in _exhibits(corpus):
        assert e.scenario is not None and e.expected is not None
        s = parse(e.scenario, profile, corpus.tour)
        assert _narrative_chars(s.text) == e.expected.narrative_chars, e.id
        assert len(s.spans) == e.expected.tags_total, e.id
        drops = [m for m in e.expected.mistakes if m.kind == "drop"]
        repairs = [m for m in e.expected.mistakes if m.kind == "repair"]
        assert len(s.tags) == e.expected.tags_total - len(drops), e.id
        assert len(s.errors) == len(drops), (e.id, s.errors)
        by_raw = {t.raw: t for t in s.tags}
        for m in repairs:
            assert m.tag in by_raw, (e.id, m.tag)
            tag = by_raw[m.tag]
            assert tag.canonical == m.expected
            warned = [d for d in s.warnings if d.line == tag.line and d.fix == m.expected]
            assert warned, (e.id, m.tag)
            assert all(m.expected in d.message for d in warned)
        for m in drops:
            assert m.tag not in by_raw
            assert any(m.tag in d.message for d in s.errors), (e.id, m.tag)
            assert m.tag not in s.text
        # only the deliberate mistakes draw diagnostics
        mistake_lines_cols = {(t.line, t.col) for t in s.tags if t.raw in {m.tag for m in repairs}}
        for d in s.warnings:
            assert any(d.line == ln and d.col >= c for ln, c in mistake_lines_cols), (e.id, d)


def test_baselines_are_clean_and_say_the_same(profile: Profile, corpus: Corpus) -> None:
    for e in _exhibits(corpus):
        assert e.baseline is not None and e.expected is not None
        s = parse(e.baseline, profile, corpus.tour)
        assert s.diagnostics == (), (e.id, s.diagnostics)
        assert _narrative_chars(s.text) == e.expected.narrative_chars, e.id
        assert len(s.tags) == len(s.spans) > 0


def _paper_listing() -> str:
    if not PAPER.is_file():
        pytest.skip("the paper is not beside the repository")
    src = PAPER.read_text(encoding="utf-8")
    return src.split("\\begin{lstlisting}")[1].split("\\end{lstlisting}")[0]


def test_paper_listing_lints_to_eleven_tags(profile: Profile) -> None:
    listing = _paper_listing()
    s = parse(listing, profile)
    assert len(s.tags) == 11
    assert not s.has_errors
    assert {d.code for d in s.warnings} == {"wrapper", "latex-escape"}
    assert sum(d.code == "wrapper" for d in s.warnings) == 11
    for junk in ("(*@", "@*)", "\\textbf", "{", "}", "<", ">", "\\_"):
        assert junk not in s.text
    assert [t.canonical for t in s.tags][:2] == ["<facial:angry>", "<anim:right_arm;show_space;1>"]
    assert s.tags[-1].canonical == "<facial:joy>"
    assert s.text.strip().startswith("Ah, the Mentor-1")
    assert s.text.strip().endswith("a side of AI!")
