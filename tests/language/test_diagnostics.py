"""Diagnostics: the compiler-style line, the dict form, and the documented code table."""

from __future__ import annotations

from pathlib import Path

from mentorguide.language import CODES, Diagnostic

DOCS = Path(__file__).resolve().parents[2] / "docs" / "scenario-language.md"


def test_format_and_dict() -> None:
    d = Diagnostic("warning", "near-miss", "x read as y", 3, 14, "<facial:joy>")
    assert d.format("a.txt") == "a.txt:3:14: warning[near-miss]: x read as y"
    assert d.to_dict() == {
        "severity": "warning",
        "code": "near-miss",
        "message": "x read as y",
        "line": 3,
        "col": 14,
        "fix": "<facial:joy>",
    }


def test_every_code_is_in_the_language_reference() -> None:
    text = DOCS.read_text(encoding="utf-8")
    for code, (severity, meaning) in CODES.items():
        assert f"`{code}`" in text, code
        assert severity in ("error", "warning", "info") and meaning
