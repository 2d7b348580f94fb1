"""Diagnostics: what the parser says about a scenario instead of raising.

Bad scenario text is data, not an exception (as pyrobosim returns an ``ExecutionResult``):
every problem becomes a :class:`Diagnostic` with a severity, a stable code from
:data:`CODES`, a message that says what was found and what it became, the 1-based line and
column in the source, and a suggested fix (usually the canonical tag).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["CODES", "QUOTE_LIMIT", "Diagnostic", "Severity", "shorten"]

QUOTE_LIMIT = 60
"""The most characters of input text a diagnostic quotes (a 1 MB param is not echoed)."""


def shorten(text: str, limit: int = QUOTE_LIMIT) -> str:
    """``text`` cut to ``limit`` characters with ``…`` and the length, for quoting input."""
    if len(text) <= limit:
        return text
    return f"{text[: limit - 1]}… ({len(text)} characters)"


Severity = Literal["error", "warning", "info"]
"""``error``: the tag is dropped; ``warning``: it was repaired; ``info``: a remark."""

CODES: dict[str, tuple[Severity, str]] = {
    # repairs (the tag is kept, in its repaired form)
    "wrapper": ("warning", "markdown or LaTeX wrapper around a tag removed"),
    "latex-escape": ("warning", "LaTeX-escaped characters (\\_) unescaped"),
    "case": ("warning", "upper case in a tag lowered"),
    "whitespace": ("warning", "white space inside a tag removed"),
    "default-param": ("warning", "a missing optional parameter filled with its default"),
    "extra-param": ("warning", "parameters beyond the tag's signature ignored"),
    "near-miss": ("warning", "a type, agent, action or exhibit name corrected by edit distance"),
    "synonym": ("warning", "a body-part synonym replaced by the profile's agent name"),
    "type-swap": ("warning", "a pose written as an animation (or back) moved to the right type"),
    "number-format": ("warning", "a number written in a non-canonical way normalised"),
    "look-alike": (
        "warning",
        "full-width or look-alike characters in a tag (＜ｆａｃｉａｌ：, ‹…›) read as ASCII (NFKC)",
    ),
    "bidi-control": (
        "warning",
        "bidirectional control characters (U+202A-U+202E, U+2066-U+2069) removed from speech",
    ),
    "stray-bracket": (
        "warning",
        "a '<' before a dropped tag left out of speech: joined to the text after the tag it "
        "would read as a tag",
    ),
    # drops (the tag is not executed)
    "syntax": ("error", "the tag text does not follow <TYPE:PARAM;PARAM...>"),
    "unclosed-tag": ("error", "a '<' opens a tag that is not closed on its line"),
    "unknown-type": ("error", "a tag type that is not part of the language"),
    "unknown-agent": ("error", "an agent the profile does not have (for pose/anim)"),
    "unknown-name": (
        "error",
        "a pose, animation, emotion, brow position or eye tint not in the catalog",
    ),
    "unknown-exhibit": ("error", "an exhibit id the tour does not have"),
    "missing-param": ("error", "a required parameter is missing"),
    "bad-param": ("error", "a parameter of the wrong kind (not a number, not finite, not an id)"),
    "out-of-range": (
        "error",
        "a number outside its range (repetitions 1..10, 0 < pause <= 30 s, coordinates within "
        "100 m, angles -360..360 degrees)",
    ),
    # the baseline annotation format (lint --format baseline; language.baseline)
    "baseline-emotion": ("error", "a sentence without exactly one emotion tag (baseline format)"),
    "baseline-action": (
        "error",
        "a sentence without exactly one other action tag (baseline format)",
    ),
}
"""Every diagnostic code, its severity and what it means (the docs table mirrors this)."""


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One finding in a scenario, located at ``line``/``col`` (1-based) in the source."""

    severity: Severity
    code: str
    message: str
    line: int
    col: int
    fix: str | None = None

    def format(self, filename: str = "<scenario>") -> str:
        """Compiler style: ``file:line:col: warning[code]: message``."""
        return f"{filename}:{self.line}:{self.col}: {self.severity}[{self.code}]: {self.message}"

    def to_dict(self) -> dict[str, object]:
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "line": self.line,
            "col": self.col,
            "fix": self.fix,
        }
