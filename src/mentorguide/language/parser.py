"""Parse scenario text into spoken text, typed tags and diagnostics; never raise.

Two layers, so that the grammar stays the reference and parsing stays fast:

1. A scanner (one regular expression) finds tag spans in the text: a ``<`` followed by an
   identifier, up to the next ``>`` on the same line. A span without ``>`` before the end
   of its line or the next ``<`` is an *unclosed tag*, dropped with an error and kept out
   of speech. Markdown/LaTeX wrappers around a span are part of the span.
2. Each tag's text is read by the lark grammar ``scenario.lark`` (LALR). Tags already in
   the plain form ``type:p;p`` (no spaces, escapes or odd characters) take a shortcut
   that gives the same result as the grammar (a property test checks that); results are
   cached per profile and tour, since scenarios repeat the same tags.

Then :mod:`mentorguide.language.validate` checks and repairs each tag against the
language, the robot profile and the tour.
"""

from __future__ import annotations

import re
from array import array
from bisect import bisect_right
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, cast, overload

from mentorguide.errors import ScenarioError
from mentorguide.language.actions import Action, Pause
from mentorguide.language.diagnostics import Diagnostic, shorten
from mentorguide.language.repair import (
    LOOKALIKES,
    WRAPPERS,
    find_wrapper,
    normalize_lookalikes,
    strip_bidi,
    unescape_latex,
)
from mentorguide.language.transform import RawTag
from mentorguide.language.validate import Note, Outcome, Validator, validator_for
from mentorguide.profile.model import Profile
from mentorguide.tour import Tour

if TYPE_CHECKING:
    from mentorguide.protocols import Utterance

__all__ = ["Scenario", "Spans", "Tag", "Tags", "parse", "parse_action", "read_tag"]


_CANDIDATE = re.compile(r"<(?=[ \t]*[A-Za-z_:])[^<>\r\n]*>?")
"""A tag span: ``<`` + identifier start (or ``:``, a tag missing its type), up to ``>``, or unclosed up to ``<`` / line end."""

_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*:[^;<>\s\\]+(?:;[^;<>\s\\]+)*")
"""Tag text the grammar would read as type and params split at ``;`` (the shortcut)."""

_SPACE = re.compile(r"\s")
_NEWLINE = re.compile("\n")

_OPENERS = "<" + "".join(c for c, ascii_form in LOOKALIKES.items() if ascii_form == "<")
_LAST_OPENER = re.compile(f"[{_OPENERS}][^{_OPENERS}\r\n]*\\Z")
"""The last ``<`` (or look-alike) of spoken text on its line and what follows it: a tag
start once the right text is joined to it (see :func:`_unjoined`)."""

_WRAPPER_LAST_CHARS = frozenset(opening[-1] for opening, _, _ in WRAPPERS)


class Tag(NamedTuple):
    """A valid (possibly repaired) tag: its action and where it fires. Immutable.

    ``offset`` indexes :attr:`Scenario.text`: the tag fires at the speech time of the
    character there (the one that followed the tag). ``line``/``col`` (1-based) and
    ``raw`` (wrappers included) are the tag as written in the source. (A named tuple
    rather than a frozen dataclass: a scenario makes thousands, three times faster.)
    """

    index: int  # type: ignore[assignment]  # the field hides tuple.index(), on purpose
    action: Action
    offset: int
    line: int
    col: int
    raw: str

    @property
    def canonical(self) -> str:
        """The tag in canonical form, e.g. ``<anim:head;nodding;1>``."""
        return self.action.render()

    @property
    def type(self) -> str:
        return self.action.type


class Spans(Sequence[tuple[int, int]]):
    """``[start, end)`` pairs kept flat in one machine-integer array.

    Reads like a tuple of pairs (indexing, slicing, iteration, ``==`` with a tuple of
    tuples, hashing); a 1 MB scenario has ten thousand spans, and a tuple of tuples of
    ints cost about 120 bytes a span against 16 here.
    """

    __slots__ = ("_flat",)

    def __init__(self, pairs: Sequence[tuple[int, int]] | array[int] = ()) -> None:
        if isinstance(pairs, array):
            self._flat = pairs
        else:
            self._flat = array("q")
            for start, end in pairs:
                self._flat.append(start)
                self._flat.append(end)

    def __len__(self) -> int:
        return len(self._flat) // 2

    @overload
    def __getitem__(self, index: int) -> tuple[int, int]: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[tuple[int, int], ...]: ...

    def __getitem__(self, index: int | slice) -> tuple[int, int] | tuple[tuple[int, int], ...]:
        if isinstance(index, slice):
            return tuple(self)[index]
        n = len(self)
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError("span index out of range")
        flat = self._flat
        return (flat[2 * index], flat[2 * index + 1])

    def __iter__(self) -> Iterator[tuple[int, int]]:
        flat = self._flat
        for i in range(0, len(flat), 2):
            yield (flat[i], flat[i + 1])

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Spans):
            return self._flat == other._flat
        if isinstance(other, tuple | list):
            return len(other) == len(self) and all(a == b for a, b in zip(self, other, strict=True))
        return NotImplemented

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return repr(tuple(self))


class Tags(Sequence[Tag]):
    """A scenario's valid tags, kept compact; reads like the tuple of :class:`Tag` it was.

    Indexing, iteration, slicing (a tuple), ``len``, ``==`` with a tuple or list of tags,
    hashing (as the tuple's), ``+`` (a tuple), pickling and copying behave as for
    ``tuple[Tag, ...]``; each access builds the :class:`Tag` afresh (equal, not the same
    object; its ``action`` *is* the same object). A 1 MB scenario has ten thousand tags:
    a named tuple each cost about 130 bytes with its integers, against 32 here (issue 15).
    """

    __slots__ = ("_actions", "_ints", "_raws", "_refs")

    def __init__(self, tags: Iterable[Tag] = ()) -> None:
        self._ints = array("q")  # offset, line, col of each tag
        self._refs = array("I")  # index into _actions, index into _raws
        actions: list[Action] = []
        raws: list[str] = []
        by_id: dict[int, int] = {}
        by_raw: dict[str, int] = {}
        for position, tag in enumerate(tags):
            if tag.index != position:
                raise ValueError(
                    f"tag {tag.index} at position {position}: tags are numbered 0, 1, …"
                )
            action_ix = by_id.setdefault(id(tag.action), len(actions))
            if action_ix == len(actions):
                actions.append(tag.action)
            raw_ix = by_raw.setdefault(tag.raw, len(raws))
            if raw_ix == len(raws):
                raws.append(tag.raw)
            self._ints.extend((tag.offset, tag.line, tag.col))
            self._refs.extend((action_ix, raw_ix))
        self._actions = tuple(actions)
        self._raws = tuple(raws)

    @classmethod
    def _packed(
        cls, ints: array[int], refs: array[int], actions: tuple[Action, ...], raws: tuple[str, ...]
    ) -> Tags:
        """The parser's way in: the columns already built (no :class:`Tag` objects)."""
        tags = cls.__new__(cls)
        tags._ints, tags._refs, tags._actions, tags._raws = ints, refs, actions, raws
        return tags

    def __len__(self) -> int:
        return len(self._refs) // 2

    def _tag(self, i: int) -> Tag:
        ints, refs = self._ints, self._refs
        return Tag(
            i,
            self._actions[refs[2 * i]],
            ints[3 * i],
            ints[3 * i + 1],
            ints[3 * i + 2],
            self._raws[refs[2 * i + 1]],
        )

    @overload
    def __getitem__(self, index: int) -> Tag: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[Tag, ...]: ...

    def __getitem__(self, index: int | slice) -> Tag | tuple[Tag, ...]:
        if isinstance(index, slice):
            return tuple(self._tag(i) for i in range(*index.indices(len(self))))
        n = len(self)
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError("tag index out of range")
        return self._tag(index)

    def __iter__(self) -> Iterator[Tag]:
        ints, refs, actions, raws = self._ints, self._refs, self._actions, self._raws
        for i in range(len(refs) // 2):
            yield Tag(
                i,
                actions[refs[2 * i]],
                ints[3 * i],
                ints[3 * i + 1],
                ints[3 * i + 2],
                raws[refs[2 * i + 1]],
            )

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Tags | tuple | list):
            return len(other) == len(self) and all(a == b for a, b in zip(self, other, strict=True))
        return NotImplemented

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __add__(self, other: object) -> tuple[Tag, ...]:
        if isinstance(other, Tags | tuple):
            return (*self, *other)
        return NotImplemented

    def __radd__(self, other: object) -> tuple[Tag, ...]:
        if isinstance(other, tuple):
            return (*other, *self)
        return NotImplemented

    def __reduce__(self) -> tuple[type[Tags], tuple[tuple[Tag, ...]]]:
        return (Tags, (tuple(self),))

    def __repr__(self) -> str:
        return repr(tuple(self))


@dataclass(frozen=True, slots=True)
class Scenario:
    """A parsed scenario: spoken text, valid tags in order, and diagnostics.

    ``text`` is ``source`` with every span removed and nothing else changed (but
    bidirectional controls, never spoken). ``spans`` are those removed ``[start, end)``
    ranges of ``source``, in order: one per tag as written (valid or dropped, wrappers
    included), and one per stray ``<`` left out before a dropped tag (``stray-bracket``).
    """

    source: str
    text: str
    tags: Sequence[Tag]
    """A :class:`Tags` from :func:`parse` (reads like a tuple of :class:`Tag`, compact)."""
    diagnostics: tuple[Diagnostic, ...]
    spans: Sequence[tuple[int, int]] = ()
    """A :class:`Spans` from :func:`parse` (a sequence of pairs, compact)."""

    @property
    def has_errors(self) -> bool:
        return any(d.severity == "error" for d in self.diagnostics)

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.severity == "error")

    @property
    def warnings(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.severity == "warning")

    def render(self) -> str:
        """Canonical scenario text: the spoken text with canonical tags at their offsets."""
        out: list[str] = []
        prev = 0
        for tag in self.tags:
            out.append(self.text[prev : tag.offset])
            out.append(tag.action.render())
            prev = tag.offset
        out.append(self.text[prev:])
        return "".join(out)

    def utterance(self, language: str = "en") -> Utterance:
        """What a speech engine says: marks ``t<index>`` at tags, pauses as silences."""
        from mentorguide.protocols import SpeechMark, Utterance  # not on a lint's path

        marks: list[SpeechMark] = []
        pauses: list[tuple[int, float]] = []
        for t in self.tags:  # one pass: each Tag of a Tags is built as it is read
            action = t.action
            if isinstance(action, Pause):
                pauses.append((t.offset, action.seconds))
            else:
                marks.append(SpeechMark(f"t{t.index}", t.offset))
        return Utterance(
            text=self.text, language=language, marks=tuple(marks), pauses=tuple(pauses)
        )

    def to_ssml(self, language: str = "en") -> str:
        """SSML with ``<mark name="t<index>"/>`` before each tag's word, breaks for pauses."""
        from mentorguide.language.ssml import break_element, mark_element, render_ssml

        items = [
            (
                t.offset,
                break_element(t.action.seconds)
                if isinstance(t.action, Pause)
                else mark_element(f"t{t.index}"),
            )
            for t in self.tags
        ]
        return render_ssml(self.text, language, items)


# ---------------------------------------------------------------------- reading one tag


@dataclass(frozen=True, slots=True)
class _Reading:
    """One tag text read and validated: the outcome plus text-level repairs."""

    outcome: Outcome
    body: str


def _param_cols(body: str) -> tuple[int, ...]:
    """0-based column of each param inside ``<body>`` (after ``<``, ``:`` and ``;``)."""
    colon = body.find(":")
    if colon < 0:
        return ()
    cols = [colon + 2]
    for i in range(colon + 1, len(body)):
        if body[i] == ";":
            cols.append(i + 2)
    return tuple(cols)


def _read(body: str, validator: Validator) -> _Reading:
    """Read the text between ``<`` and ``>`` and validate it (cached by text)."""
    cache_ = validator.readings
    cache_ok = validator.caching
    if cache_ok:
        hit = cache_.get(body)
        if hit is not None:
            return cast(_Reading, hit)
    pre: list[Note] = []
    text = body
    if "\\" in text:
        text = unescape_latex(text)
        if text != body:
            pre.append(Note("latex-escape", "LaTeX escapes removed (\\_ → _)"))
    if _PLAIN.fullmatch(text):
        type_, _, rest = text.partition(":")
        outcome = validator.validate(RawTag(type_, tuple(rest.split(";"))))
    else:
        from mentorguide.language.grammar_reader import read_with_grammar  # lark: only here

        outcome = read_with_grammar(validator, body, text)
        if _SPACE.search(text):
            pre.append(Note("whitespace", "spaces inside the tag removed"))
    if text != text.lower():
        pre.append(Note("case", "upper case lowered"))
    if pre:
        outcome = Outcome(outcome.action, (*pre, *outcome.notes), outcome.error)
    reading = _Reading(outcome, body)
    if cache_ok and len(cache_) < 4096:
        cache_[body] = reading
    return reading


def read_tag(text: str, profile: Profile | None = None, tour: Tour | None = None) -> Outcome:
    """Read one tag (``<type:params>`` or ``type:params``): its action or its error."""
    body = text.strip()
    if body.startswith("<") and body.endswith(">"):
        body = body[1:-1]
    return _read(body, validator_for(profile, tour)).outcome


# ---------------------------------------------------------------------- the scenario


def parse(text: str, profile: Profile | None = None, tour: Tour | None = None) -> Scenario:
    """Parse scenario text; syntax only without a profile, full validation with one.

    Never raises (on any ``str``): every problem is a :class:`Diagnostic`. Two pre-passes
    keep look-alike text from being spoken silently (SPEC §2): bidirectional controls are
    removed (a warning per line), and look-alike tags (full-width ``ｆａｃｉａｌ``, ``‹…›``)
    are read as ASCII (a warning per tag). Spans, lines and columns stay those of ``text``.
    """
    validator = validator_for(profile, tour)
    source = text
    cleaned, removed = strip_bidi(source)
    scan, lookalikes = normalize_lookalikes(cleaned)
    looked = {start: end for start, end in lookalikes}
    shifts = [r - k for k, r in enumerate(removed)]  # cleaned index where removal k was

    def to_src(i: int) -> int:
        return i + bisect_right(shifts, i) if shifts else i

    def to_src_end(i: int) -> int:
        return to_src(i - 1) + 1 if shifts and i > 0 else i

    # The spoken text grows in place (``+=`` on the only reference resizes the string, in
    # CPython): joining pieces needed the pieces and the result at once, 2x the text.
    spoken = ""
    tag_ints = array("q")  # offset, line, col of each valid tag (see Tags)
    tag_refs = array("I")  # its action's and its raw text's index
    actions: list[Action] = []
    action_ix: dict[int, int] = {}  # id(action) -> index (the readings cache shares them)
    diagnostics: list[Diagnostic] = []
    spans = array("q")  # flat start, end pairs
    numbers: dict[int, int] = {}  # one int object per line and column number
    line_starts: list[int] | None = None
    raws: dict[str, str] = {}
    raw_ix: dict[str, int] = {}
    prev = 0
    tag_floor = 0  # the last valid tag's offset in the spoken text
    dropped_at: tuple[int, int] | None = None  # a dropped tag's place since that tag
    # the text pieces spoken since that tag: (offset in spoken, offset in cleaned), for
    # the source place of a stray '<' left out (see _unjoined)
    pieces: list[tuple[int, int]] = []
    strays: list[int] = []  # the cleaned offsets of the stray '<'s left out
    for m in _CANDIDATE.finditer(scan):
        start, end = m.span()
        closed = scan[end - 1] == ">"
        if closed and start and scan[start - 1] in _WRAPPER_LAST_CHARS:
            wrapper = find_wrapper(scan, start, end, prev)
        else:
            wrapper = None
        span_start, span_end = (wrapper[0], wrapper[1]) if wrapper else (start, end)
        if span_start > prev:
            if dropped_at is not None:
                spoken = _unjoined(
                    spoken,
                    cleaned[prev:span_start],
                    tag_floor,
                    dropped_at,
                    diagnostics,
                    pieces,
                    strays,
                )
                dropped_at = None
            pieces.append((len(spoken), prev))
            spoken += cleaned[prev:span_start]
        prev = span_end
        src_start, src_end, src_tag = to_src(span_start), to_src_end(span_end), to_src(start)
        spans.append(src_start)
        spans.append(src_end)
        if line_starts is None:
            line_starts = [0, *(i.end() for i in _NEWLINE.finditer(source))]
        if len(line_starts) == 1:
            line, line_start = 1, 0
        else:
            line = bisect_right(line_starts, src_start)
            line_start = line_starts[line - 1]
            line = numbers.setdefault(line, line)
        col = src_start - line_start + 1
        col = numbers.setdefault(col, col)
        tag_col = src_tag - line_start + 1
        raw = source[src_start:src_end]
        raw = raws.setdefault(raw, raw)  # one string per distinct tag text (a few dozen)
        if start in looked:
            read_as = scan[start:end]
            diagnostics.append(
                Diagnostic(
                    "warning",
                    "look-alike",
                    f"full-width or look-alike characters in {shorten(raw)} read as "
                    f"{shorten(read_as)} (NFKC)",
                    line,
                    tag_col,
                    read_as if len(read_as) <= 80 else None,
                )
            )
        if not closed:
            body = scan[start + 1 : end]
            where = (
                "the next '<'" if end < len(scan) and scan[end] == "<" else "the end of the line"
            )
            diagnostics.append(
                Diagnostic(
                    "error",
                    "unclosed-tag",
                    f"tag '{shorten(raw)}' is not closed before {where}; it is dropped and "
                    "not spoken",
                    line,
                    tag_col,
                    shorten(f"<{body.strip()}>"),
                )
            )
            dropped_at = dropped_at or (line, tag_col)
            continue
        reading = _read(scan[start + 1 : end - 1], validator)
        outcome = reading.outcome
        if outcome.action is None:
            err = outcome.error
            assert err is not None
            diagnostics.append(
                Diagnostic(
                    "error",
                    err.code,
                    f"{err.message}; the tag {shorten(raw)} is dropped",
                    line,
                    tag_col + _col_of(reading, err.param),
                    err.fix,
                )
            )
            dropped_at = dropped_at or (line, tag_col)
            continue
        if wrapper is not None or outcome.notes:
            _report(diagnostics, outcome, reading, wrapper, raw, line, col, tag_col)
        ix = action_ix.setdefault(id(outcome.action), len(actions))
        if ix == len(actions):
            actions.append(outcome.action)
        tag_floor = len(spoken)
        dropped_at = None  # a tag between: the render keeps the two apart
        pieces.clear()
        tag_ints.extend((tag_floor, line, col))
        tag_refs.extend((ix, raw_ix.setdefault(raw, len(raw_ix))))
    if prev == 0:
        spoken = cleaned
    else:
        if dropped_at is not None and prev < len(cleaned):
            spoken = _unjoined(
                spoken, cleaned[prev:], tag_floor, dropped_at, diagnostics, pieces, strays
            )
        spoken += cleaned[prev:]
    for at in strays:  # each is a span of its own, among the tags'
        _insert_span(spans, to_src(at))
    if removed:
        diagnostics = sorted([*_bidi_warnings(source, removed), *diagnostics], key=_where)
    tags = Tags._packed(tag_ints, tag_refs, tuple(actions), tuple(raw_ix))
    return Scenario(source, spoken, tags, tuple(diagnostics), Spans(spans))


def _unjoined(
    spoken: str,
    piece: str,
    floor: int,
    dropped_at: tuple[int, int],
    diagnostics: list[Diagnostic],
    pieces: list[tuple[int, int]],
    strays: list[int],
) -> str:
    """``spoken`` without the ``<`` that ``piece`` would make a tag start of.

    A ``<`` before a dropped tag is text (``<<:>facial`` speaks ``<``): joined to the text
    after the dropped span it reads as a tag, which the canonical render cannot write as
    text (the language has no escape), so a render read again would lose it. The stray
    ``<`` is broken markup, not speech: it is left out with a warning at the dropped tag,
    and its place in the cleaned text is added to ``strays`` (it becomes a span: the
    spoken text stays the source minus its spans). ``pieces`` are the (spoken, cleaned)
    offsets of the text spoken since the last kept tag (``floor``; only that text is
    looked at: the render writes that tag between); they are kept true as it shrinks.
    """
    found = False
    while (last := _LAST_OPENER.search(spoken, floor)) is not None:
        head = last.group()
        joint, _ = normalize_lookalikes(head + piece[:256])  # a look-alike tag is one too
        tag = _CANDIDATE.match(joint)
        if tag is None or tag.end() <= len(head):
            break
        at = last.start()
        spoken = spoken[:at] + spoken[at + 1 :]
        found = True
        k = bisect_right([said for said, _ in pieces], at) - 1  # the '<' was spoken from
        said, clean = pieces[k]
        strays.append(clean + at - said)
        # the rest of that piece goes on at `at`, and every later piece one earlier
        head_piece = [(said, clean)] if at > said else []
        later = [(s - 1, c) for s, c in pieces[k + 1 :]]
        pieces[k:] = [*head_piece, (at, clean + at - said + 1), *later]
    if found:
        line, col = dropped_at
        diagnostics.append(
            Diagnostic(
                "warning",
                "stray-bracket",
                "a '<' before the dropped tag here would start a tag with the text after "
                "it; it is not spoken",
                line,
                col,
                None,
            )
        )
    return spoken


def _insert_span(spans: array[int], start: int) -> None:
    """Add the one-character span at ``start`` to the flat (start, end) pairs, in order
    (a stray ``<`` is rare and lies after most spans: found from the end)."""
    j = len(spans)
    while j and spans[j - 2] > start:
        j -= 2
    spans[j:j] = array("q", (start, start + 1))


def _where(d: Diagnostic) -> tuple[int, int]:
    return (d.line, d.col)


def _bidi_warnings(source: str, removed: tuple[int, ...]) -> list[Diagnostic]:
    """One warning per line that had bidirectional controls (they are not spoken)."""
    out: list[Diagnostic] = []
    line, line_start, scanned = 1, 0, 0
    by_line: dict[int, list[int]] = {}
    first_col: dict[int, int] = {}
    for index in removed:
        newlines = source.count("\n", scanned, index)
        if newlines:
            line += newlines
            line_start = source.rfind("\n", 0, index) + 1
        scanned = index
        by_line.setdefault(line, []).append(index)
        first_col.setdefault(line, index - line_start + 1)
    for number, indices in by_line.items():
        names = sorted({f"U+{ord(source[i]):04X}" for i in indices})
        out.append(
            Diagnostic(
                "warning",
                "bidi-control",
                f"{len(indices)} bidirectional control character(s) ({', '.join(names)}) "
                f"removed: they are not spoken and could make the text read otherwise than "
                f"it is said",
                number,
                first_col[number],
            )
        )
    return out


def _report(
    diagnostics: list[Diagnostic],
    outcome: Outcome,
    reading: _Reading,
    wrapper: tuple[int, int, str] | None,
    raw: str,
    line: int,
    col: int,
    tag_col: int,
) -> None:
    """Warnings for a repaired tag: each repair, saying what the tag became."""
    assert outcome.action is not None
    canonical = outcome.action.render()
    if wrapper is not None:
        diagnostics.append(
            Diagnostic(
                "warning",
                "wrapper",
                f"{wrapper[2]} around the tag removed; {shorten(raw)} became {canonical}",
                line,
                col,
                canonical,
            )
        )
    for note in sorted(outcome.notes, key=lambda n: _col_of(reading, n.param)):
        diagnostics.append(
            Diagnostic(
                "warning",
                note.code,
                f"{note.message}; the tag became {canonical}",
                line,
                tag_col + _col_of(reading, note.param),
                canonical,
            )
        )


def _col_of(reading: _Reading, param: int) -> int:
    """Column of a param inside the tag; a missing param points at the closing ``>``."""
    if param < 0:
        return 0
    cols = _param_cols(reading.body)
    return cols[param] if param < len(cols) else len(reading.body) + 1


def parse_action(text: str, profile: Profile | None = None) -> Action:
    """One tag, with or without brackets (``"pose:right_arm;neutral"``) → its action.

    Raises :class:`~mentorguide.errors.ScenarioError` when it is not exactly one valid tag.
    """
    body = text.strip()
    wrapped = body if body.startswith("<") else f"<{body}>"
    scenario = parse(wrapped, profile)
    if len(scenario.tags) != 1 or scenario.has_errors or scenario.text.strip():
        problems = "; ".join(d.message for d in scenario.errors) or "not a single tag"
        raise ScenarioError(
            f"action {text!r}: {problems}; write one tag as TYPE:PARAM;PARAM, "
            f"e.g. 'pose:right_arm;neutral'"
        )
    return scenario.tags[0].action
