"""Repairs of LLM-style mistakes in tags (SPEC §2), kept apart from the grammar.

The grammar stays strict; what LLMs get wrong is fixed here, each fix reported as a
warning that says what the tag became: markdown/LaTeX wrappers around a tag, LaTeX
escapes (``right\\_arm``), look-alike characters inside a tag (full-width ``ｆａｃｉａｌ``,
``‹…›``: read as ASCII, NFKC), bidirectional controls (removed), and near-miss names (a small edit distance, or a synonym
from the profile's ``[synonyms]`` table, e.g. ``right_hand`` → ``right_arm``).
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterable, Mapping

__all__ = [
    "BIDI_CONTROLS",
    "LOOKALIKES",
    "WRAPPERS",
    "find_wrapper",
    "max_distance",
    "nearest",
    "normalize_lookalikes",
    "normalize_name",
    "osa_distance",
    "strip_bidi",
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
    ("<", ">", "doubled angle brackets"),  # <<facial:joy>>: spoken, they read "<>"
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


# ---------------------------------------------------------------------- look-alike text

BIDI_CONTROLS = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
"""Bidirectional embedding, override and isolate controls (SPEC §2): never spoken."""

_BIDI = re.compile("[\u202a-\u202e\u2066-\u2069]")

LOOKALIKES: dict[str, str] = {
    **dict.fromkeys("\u2039\u3008\u27e8\u2329\u02c2\u1438\ufe64\uff1c", "<"),
    **dict.fromkeys("\u203a\u3009\u27e9\u232a\u02c3\u1433\ufe65\uff1e", ">"),
    **dict.fromkeys("\uff1a\ufe55\ua789\u2236\u02d0", ":"),
    **dict.fromkeys("\uff1b\ufe54\u037e", ";"),
}
"""Characters read as ``<``, ``>``, ``:`` and ``;`` inside what looks like a tag; other
compatibility forms (full-width letters and digits, ideographic space) go through NFKC."""

_HINT = re.compile("[\u2039\u3008\u27e8\u2329\u02c2\u1438\ufe64\uff1c\uff01-\uff5e\u3000]")
"""Characters that can start or form a look-alike tag (a quick test before the scan)."""
_OPENER = re.compile("[<\u2039\u3008\u27e8\u2329\u02c2\u1438\ufe64\uff1c]")


def _ascii_form(char: str) -> str:
    """The one character ``char`` stands for inside a tag (itself when nothing else)."""
    if char < "\x80":
        return char
    mapped = LOOKALIKES.get(char)
    if mapped is not None:
        return mapped
    normal = unicodedata.normalize("NFKC", char)
    return normal if len(normal) == 1 else char


def _identifier_char(char: str, first: bool) -> bool:
    return char.isascii() and (char.isalpha() or char == "_" or (not first and char.isdigit()))


def normalize_lookalikes(text: str) -> tuple[str, tuple[tuple[int, int], ...]]:
    """``text`` with every look-alike tag span read as ASCII, one character for one.

    A look-alike tag is an opening ``<`` (or a look-alike of it), optional spaces, an
    identifier and a ``:``, where any of these is a full-width or other compatibility
    form; its span runs to the closing ``>`` (or look-alike), the line end or the next
    opener, as an ordinary tag's does. Characters in a span are replaced by their NFKC
    form when that is one character, so offsets do not move. Returns the new text and the
    ``[start, end)`` spans that changed.
    """
    if not _HINT.search(text):
        return text, ()
    out = list(text)
    changed: list[tuple[int, int]] = []
    n = len(text)
    pos = 0
    for m in _OPENER.finditer(text):
        start = m.start()
        if start < pos:
            continue
        i = start + 1
        while i < n and _ascii_form(text[i]) in " \t":
            i += 1
        first = i
        while i < n and _identifier_char(_ascii_form(text[i]), i == first):
            i += 1
        if i == first or i >= n or _ascii_form(text[i]) != ":":
            continue
        end = i + 1
        while end < n:
            c = _ascii_form(text[end])
            if c in "<\r\n":
                break
            end += 1
            if c == ">":
                break
        forms = [_ascii_form(c) for c in text[start:end]]
        if "".join(forms) != text[start:end]:
            out[start:end] = forms
            changed.append((start, end))
        pos = end
    if not changed:
        return text, ()
    return "".join(out), tuple(changed)


def strip_bidi(text: str) -> tuple[str, tuple[int, ...]]:
    """``text`` without bidirectional controls, and where they were (source indices)."""
    if not _BIDI.search(text):
        return text, ()
    removed = tuple(m.start() for m in _BIDI.finditer(text))
    return _BIDI.sub("", text), removed
