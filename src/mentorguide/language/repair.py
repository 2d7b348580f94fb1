"""Repairs of LLM-style mistakes in tags (SPEC §2), kept apart from the grammar.

The grammar stays strict; what LLMs get wrong is fixed here, each fix reported as a
warning that says what the tag became: markdown/LaTeX wrappers around a tag, LaTeX
escapes (``right\\_arm``), and near-miss names (a small edit distance, or a synonym
from the profile's ``[synonyms]`` table, e.g. ``right_hand`` → ``right_arm``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

__all__ = [
    "WRAPPERS",
    "find_wrapper",
    "max_distance",
    "nearest",
    "normalize_name",
    "osa_distance",
    "unescape_latex",
]

WRAPPERS: tuple[tuple[str, str, str], ...] = (
    ("(*@\\textbf{", "}@*)", "LaTeX listing escape with \\textbf"),
    ("(*@\\textit{", "}@*)", "LaTeX listing escape with \\textit"),
    ("(*@\\emph{", "}@*)", "LaTeX listing escape with \\emph"),
    ("(*@", "@*)", "LaTeX listing escape"),
    ("\\textbf{", "}", "LaTeX \\textbf"),
    ("\\textit{", "}", "LaTeX \\textit"),
    ("\\emph{", "}", "LaTeX \\emph"),
    ("\\texttt{", "}", "LaTeX \\texttt"),
    ("***", "***", "markdown bold italics"),
    ("**", "**", "markdown bold"),
    ("__", "__", "markdown bold"),
    ("*", "*", "markdown italics"),
    ("``", "``", "markdown code"),
    ("`", "`", "markdown code"),
)
"""(opening, closing, description) pairs, the longest first so the widest one wins."""

_WRAPPER_LAST_CHARS = frozenset(p[-1] for p, _, _ in WRAPPERS)


def find_wrapper(source: str, start: int, end: int, floor: int) -> tuple[int, int, str] | None:
    """A wrapper pair around ``source[start:end]`` not reaching before ``floor``.

    Returns the widened span and the wrapper's description, or ``None``.
    """
    if start == 0 or source[start - 1] not in _WRAPPER_LAST_CHARS:
        return None
    for opening, closing, what in WRAPPERS:
        o = start - len(opening)
        if o >= floor and source.startswith(opening, o) and source.startswith(closing, end):
            return (o, end + len(closing), what)
    return None


_LATEX_ESCAPE = re.compile(r"\\([_&%$#{}])")


def unescape_latex(text: str) -> str:
    """``right\\_arm`` → ``right_arm`` (also ``\\&``, ``\\%``, ``\\$``, ``\\#``, braces)."""
    return _LATEX_ESCAPE.sub(r"\1", text)


_NAME_SEPARATORS = re.compile(r"[\s\-]+")


def normalize_name(text: str) -> str:
    """Lower case, runs of spaces or hyphens inside a name become ``_``."""
    return _NAME_SEPARATORS.sub("_", text.strip().lower())


def osa_distance(a: str, b: str, limit: int = 3) -> int:
    """Optimal-string-alignment edit distance (insert, delete, substitute, swap).

    Stops early and returns ``limit + 1`` once the distance must exceed ``limit``.
    """
    if a == b:
        return 0
    la, lb = len(a), len(b)
    if abs(la - lb) > limit:
        return limit + 1
    prev2: list[int] = []
    prev = list(range(lb + 1))
    for i in range(1, la + 1):
        cur = [i] + [0] * lb
        row_min = i
        ca = a[i - 1]
        for j in range(1, lb + 1):
            cost = 0 if ca == b[j - 1] else 1
            v = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost)
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == b[j - 1]:
                v = min(v, prev2[j - 2] + 1)
            cur[j] = v
            row_min = min(row_min, v)
        if row_min > limit:
            return limit + 1
        prev2, prev = prev, cur
    return prev[lb]


def max_distance(name: str) -> int:
    """How far a near miss may be: 1 edit for names up to 4 letters, else 2."""
    return 1 if len(name) <= 4 else 2


def nearest(
    name: str,
    candidates: Iterable[str],
    synonyms: Mapping[str, str] | None = None,
) -> tuple[str, str] | None:
    """The one candidate ``name`` most likely meant, and how (``synonym``/``near-miss``).

    ``None`` when nothing is close, or when two candidates are equally close (a guess
    between them would be a coin toss, so the tag is better dropped with an error).
    """
    pool = tuple(candidates)
    if synonyms:
        target = synonyms.get(name)
        if target is not None and target in pool:
            return (target, "synonym")
    limit = max_distance(name)
    best: str | None = None
    best_d = limit + 1
    tie = False
    for cand in pool:
        d = osa_distance(name, cand, limit)
        if d < best_d:
            best, best_d, tie = cand, d, False
        elif d == best_d and d <= limit:
            tie = True
    if best is None or best_d > limit or tie:
        if synonyms:  # a near miss of a synonym: "right_hnad" → right_hand → right_arm
            for syn, target in synonyms.items():
                if target in pool and osa_distance(name, syn, limit) <= limit:
                    return (target, "synonym")
        return None
    return (best, "near-miss")
