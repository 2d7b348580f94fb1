"""A live view of a scenario in the terminal: what is said, what each body part does.

In a terminal (stdout is a TTY) it redraws a small block in place with plain ANSI codes:
the sentence being spoken (the current word in bold) and one line per resource with the
action running on it, its source and progress. Elsewhere (a pipe, a log file, CI) it
prints plain lines instead: each sentence when it starts and each action when it starts.
It only watches: it is a trace sink plus a speech listener and never changes a run.

The block fits the terminal: its width is read at every redraw
(``shutil.get_terminal_size``, so a resized window is followed), every line is cut to
one column less than that (a line never wraps, so the redraw never leaves stale copies
behind) and a cut is marked with "…" (words before the current one too). ``NO_COLOR``
(any non-empty value, no-color.org) drops every colour and style code; the cursor moves
that redraw in place stay.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
import shutil
import sys
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TextIO

from mentorguide.profile import Profile
from mentorguide.protocols import SpeechEvent

__all__ = ["LiveView"]

_SENTENCE = re.compile(r"[^.!?…]+[.!?…]*[\"»”')]*")
_BOLD, _DIM, _RESET, _CYAN, _YELLOW = "\x1b[1m", "\x1b[2m", "\x1b[0m", "\x1b[36m", "\x1b[33m"
_CLEAR_LINE = "\x1b[2K"
_CLEAR_BELOW = "\x1b[J"
_SGR = re.compile(r"\x1b\[[0-9;]*m")
_ELLIPSIS = "…"
_HOLDING = ("pose:", "facial:", "brows:", "eyes:", "look:", "turn:")
"""Actions whose result stays after they complete (an animation returns, a pose holds)."""


@dataclass
class _Running:
    action_id: str
    action: str
    source: str
    progress: float = 0.0


class LiveView:
    """Shows one run live. Use as ``async with LiveView(profile) as view:`` and pass
    ``view.on_trace`` to ``Trace.add_sink`` and ``view.on_speech`` to the player.

    ``tty`` forces in-place (True) or plain-line (False) output; ``refresh`` is the
    redraw period in seconds (in-place mode only). ``width`` fixes the width in columns
    (default: the terminal's, read again at every redraw); ``color`` forces colour on or
    off (default: on unless ``NO_COLOR`` is set).
    """

    def __init__(
        self,
        profile: Profile,
        *,
        stream: TextIO | None = None,
        tty: bool | None = None,
        refresh: float = 0.1,
        title: str = "",
        width: int | None = None,
        color: bool | None = None,
    ) -> None:
        self.stream = stream or sys.stdout
        self.tty = self.stream.isatty() if tty is None else tty
        self.refresh = refresh
        self.title = title
        self.fixed_width = width
        self.color = not os.environ.get("NO_COLOR") if color is None else color
        self.resources: tuple[str, ...] = profile.resources
        self.running: dict[str, _Running] = {}
        self.held: dict[str, str] = {}
        """What an idle resource still shows: the last pose, expression, gaze or heading."""
        self.text = ""
        self.word: tuple[int, int] | None = None
        self.t = 0.0
        self.speaking = False
        self._sentence: tuple[int, int] | None = None
        self._drawn_lines = 0
        self._dirty = False
        self._task: asyncio.Task[None] | None = None
        self._gone = False
        self.status: Callable[[], str] | None = None
        """Where the tour is (a line above the sentence), when a tour runs."""
        self.keys_help = ""
        """The operator keys, shown under the status line."""
        self.notice = ""
        """The last operator message (a key's result, the goto prompt)."""

    @property
    def width(self) -> int:
        """Columns to draw in: the fixed ``width``, else the terminal's now (≥ 20)."""
        if self.fixed_width is not None:
            return max(20, self.fixed_width)
        return max(20, shutil.get_terminal_size((80, 24)).columns)

    # ------------------------------------------------------------------ inputs

    def on_speech(self, event: SpeechEvent) -> None:
        """Speech listener: follow the words."""
        if event.kind == "start":
            self.speaking = True
        elif event.kind == "end":
            self.speaking = False
        elif event.kind == "word" and event.offset is not None:
            self.word = (event.offset, event.offset + (event.length or 0))
            sentence = self._sentence_at(event.offset)
            if sentence != self._sentence:
                self._sentence = sentence
                if not self.tty and sentence is not None:
                    self._line(
                        f"[{event.t:6.1f} s] “{self._clip(self.text[sentence[0] : sentence[1]].strip())}”"
                    )
        self._dirty = True

    def on_trace(self, event: dict[str, Any]) -> None:
        """Trace sink: follow actions starting and ending on each resource."""
        kind = event.get("event")
        self.t = float(event.get("t", self.t))
        if kind == "speech_start":
            self.text = str(event.get("text", ""))
        elif kind == "start":
            running = _Running(
                str(event.get("action_id", "")),
                str(event.get("action", "")),
                str(event.get("source", "")),
            )
            for resource in event.get("resources", ()):
                self.running[resource] = running
            if not self.tty:
                where = ",".join(event.get("resources", ())) or str(event.get("agent", ""))
                self._line(
                    f"[{self.t:6.1f} s]   {where:<22} ▸ {running.action}  ({running.source})"
                )
        elif kind == "progress":
            action_id = event.get("action_id")
            for running in self.running.values():
                if running.action_id == action_id:
                    running.progress = float(event.get("progress", 0.0))
        elif kind in ("complete", "cancel", "fail"):
            action_id = event.get("action_id")
            for resource in [r for r, x in self.running.items() if x.action_id == action_id]:
                finished = self.running.pop(resource)
                if kind == "complete" and finished.action.startswith(_HOLDING):
                    self.held[resource] = finished.action
                else:
                    self.held.pop(resource, None)
            if not self.tty and kind != "complete":
                self._line(
                    f"[{self.t:6.1f} s]   {event.get('agent', '')!s:<22} ✕ {event.get('action', '')} {kind}"
                )
        elif kind in _TOUR_LINES and not self.tty:
            self._line(f"[{self.t:6.1f} s] {_TOUR_LINES[kind](event)}")
        elif kind == "ignore" and not self.tty and event.get("source") == "scenario":
            self._line(
                f"[{self.t:6.1f} s]   {event.get('agent', '')!s:<22} · {event.get('action', '')} ignored"
            )
        self._dirty = True

    # ------------------------------------------------------------------ drawing

    async def __aenter__(self) -> LiveView:
        if self.tty:
            if self.title:
                self._write(self._style(_fit(f"{_BOLD}{self.title}{_RESET}", self.width - 1)))
                self._write("\n")
            self._task = asyncio.get_running_loop().create_task(self._redraw_loop())
        elif self.title:
            self._line(self.title)
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
            self.draw()

    async def _redraw_loop(self) -> None:
        while True:
            if self._dirty:
                self.draw()
            await asyncio.sleep(self.refresh)

    def frame(self) -> list[str]:
        """The block shown in place: sentence, then one line per resource, each cut to
        the width (less one column, so no line wraps), without style codes under
        ``NO_COLOR``."""
        cols = self.width - 1
        lines = []
        if self.status is not None:
            lines.append(f"{_BOLD}{self.status()}{_RESET}")
            lines.append(f"{_DIM}{self.keys_help}{_RESET}  {self.notice}")
        lines.append(self._sentence_line(cols))
        name_w = min(10, max((len(r) for r in self.resources), default=4))
        for resource in self.resources:
            running = self.running.get(resource)
            if running is None:
                held = self.held.get(resource)
                holds = f" · holds {held}" if held else ""
                lines.append(f"  {resource:<{name_w}} {_DIM}idle{holds}{_RESET}")
                continue
            colour = _CYAN if running.source == "scenario" else _DIM
            bar = _bar(running.progress, 10 if cols >= 60 else 5)
            # the action column shrinks first, so the bar and the source stay in view
            action_w = min(
                34, max(8, cols - (3 + name_w) - (2 + _visible(bar)) - len(running.source))
            )
            action = _cut(running.action, action_w)
            lines.append(
                f"  {resource:<{name_w}} {colour}{action:<{action_w}}{_RESET} {bar} "
                f"{_DIM}{running.source}{_RESET}"
            )
        return [self._style(_fit(line, cols)) for line in lines]

    def draw(self) -> None:
        self._dirty = False
        lines = self.frame()
        out = []
        if self._drawn_lines:
            out.append(f"\x1b[{self._drawn_lines}F{_CLEAR_BELOW}")  # the old block, gone
        for line in lines:
            out.append(f"{_CLEAR_LINE}{line}\n")
        self._write("".join(out))
        self._drawn_lines = len(lines)

    def _style(self, line: str) -> str:
        return line if self.color else _SGR.sub("", line)

    def _sentence_line(self, cols: int) -> str:
        """The time and the sentence with the current word in bold, cut around the word
        to ``cols`` columns, each cut shown as "…"."""
        head = f"{_YELLOW}{self.t:6.1f} s{_RESET} "
        if self._sentence is None or self.word is None:
            return head + (_DIM + "(silence)" + _RESET if not self.speaking else "")
        s0, s1 = self._sentence
        w0, w1 = self.word
        before = _squeeze(self.text[s0:w0].lstrip())
        word = _squeeze(self.text[w0:w1])
        after = _squeeze(self.text[w1:s1].rstrip())
        room = max(1, cols - _visible(head) - 2)  # the quotes
        word = _cut(word, room)
        avail = room - _visible(word)
        if _visible(before) + _visible(after) > avail:
            # a third of what is left goes to the words after, the rest to those before
            after_room = min(_visible(after), max(1, avail // 3)) if after else 0
            before_room = max(0, avail - after_room)
            if _visible(before) < before_room:
                before_room = _visible(before)
                after_room = avail - before_room
            before = _cut_left(before, before_room)
            after = _cut(after, after_room)
        return f"{head}“{before}{_BOLD}{word}{_RESET}{after}”"

    def _sentence_at(self, offset: int) -> tuple[int, int] | None:
        for m in _SENTENCE.finditer(self.text):
            if m.start() <= offset < m.end():
                return (m.start(), m.end())
        return None

    def _clip(self, text: str) -> str:
        text = " ".join(text.split())
        return text if len(text) <= self.width else text[: self.width - 1] + "…"

    def _line(self, text: str) -> None:
        self._write(text + "\n")

    def _write(self, text: str) -> None:
        """Write, and go quiet for good if the stream is gone (``| head``, a closed
        terminal): a viewer must never break the run it watches."""
        if self._gone:
            return
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            self._gone = True


_TOUR_LINES: dict[str, Callable[[dict[str, Any]], str]] = {
    "exhibit_start": lambda e: f"▶ exhibit {e.get('exhibit')}: {e.get('title', '')}",
    "nav_start": lambda e: (
        f"  navigating to {e.get('goal')} ({e.get('distance')} m, attempt {e.get('attempt')})"
    ),
    "nav_done": lambda e: f"  arrived after {e.get('duration')} s",
    "nav_fail": lambda e: f"  navigation failed: {e.get('reason')}",
    "exhibit_done": lambda e: (
        f"  {e.get('exhibit')}: {e.get('outcome')}"
        + (f" ({e.get('reason')})" if e.get("reason") else "")
    ),
    "operator": lambda e: f"  operator ({e.get('source')}): {e.get('command')} → {e.get('result')}",
    "pause": lambda e: "  ‖ paused",
    "resume": lambda e: "  ▶ resumed",
    "tour_done": lambda e: f"■ tour done: {e.get('reason')}",
}
"""Tour events as plain lines (not a terminal)."""


def _width(ch: str) -> int:
    """Columns a character takes: 2 for wide East Asian ones, 0 for combining marks."""
    if unicodedata.combining(ch):
        return 0
    return 2 if unicodedata.east_asian_width(ch) in ("W", "F") else 1


def _visible(text: str) -> int:
    """Columns ``text`` takes on screen (style codes take none)."""
    return sum(_width(ch) for ch in _SGR.sub("", text))


def _cut(text: str, cols: int) -> str:
    """``text`` in at most ``cols`` columns, its end replaced by "…" when cut."""
    if _visible(text) <= cols:
        return text
    if cols <= 0:
        return ""
    out, used = [], 0
    for ch in text:
        w = _width(ch)
        if used + w > cols - 1:
            break
        out.append(ch)
        used += w
    return "".join(out) + _ELLIPSIS


def _cut_left(text: str, cols: int) -> str:
    """``text`` in at most ``cols`` columns, its start replaced by "…" when cut."""
    if _visible(text) <= cols:
        return text
    return _cut(text[::-1], cols)[::-1] if cols > 0 else ""


def _fit(line: str, cols: int) -> str:
    """A styled line cut to ``cols`` visible columns, "…" at the cut, styles closed."""
    if _visible(line) <= cols:
        return line
    out, used, i = [], 0, 0
    while i < len(line):
        m = _SGR.match(line, i)
        if m is not None:
            out.append(m.group())
            i = m.end()
            continue
        w = _width(line[i])
        if used + w > cols - 1:
            break
        out.append(line[i])
        used += w
        i += 1
    return "".join(out) + _ELLIPSIS + _RESET


def _squeeze(text: str) -> str:
    """Runs of white space (left where tags were removed) shown as one space."""
    return re.sub(r"\s+", " ", text)


def _bar(fraction: float, width: int = 10) -> str:
    filled = max(0, min(width, round(fraction * width)))
    return "▕" + "█" * filled + "·" * (width - filled) + "▏"
