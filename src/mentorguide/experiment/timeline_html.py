"""The timeline picture: one scenario run as a self-contained HTML/SVG page.

Rows: the speech (words placed at their speech times, tag marks, pauses) and one row per
physical resource; a bar per executing action, coloured by who asked for it (scenario,
default, background, stop); a cut mark where an action was cancelled, naming what cut
it; markers for ignored and delayed tags at their time. Hovering anything shows its
details (SVG ``<title>``). No scripts, no fonts, no CDN: the file opens offline.

Each drawn element carries ``data-*`` attributes (action id, start, end, resource) so a
browser test can check that the bars are where the trace says.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mentorguide.experiment.lifecycle import (
    ActionRecord,
    action_records,
    speech_intervals,
    trace_window,
)
from mentorguide.experiment.metrics import idle_channels
from mentorguide.profile import Profile
from mentorguide.trace import TraceEvent, timed

__all__ = [
    "SOURCE_COLOURS",
    "TimelineLayout",
    "legend_html",
    "render_timeline",
    "timeline_css",
    "timeline_svg",
    "write_timeline",
]

SOURCE_COLOURS: dict[str, str] = {
    "scenario": "#4c78a8",
    "default": "#54a24b",
    "background": "#f58518",
    "stop": "#8c8c8c",
}
"""Bar colour per action source (colour-blind-safe Tableau hues)."""

_CUT = "#d62728"
_IGNORED = "#b279a2"
_DELAYED = "#e6a700"


@dataclass(frozen=True, slots=True)
class TimelineLayout:
    """Geometry of the picture, in pixels."""

    px_per_s: float = 80.0
    label_w: float = 110.0
    row_h: float = 24.0
    speech_h: float = 52.0
    axis_h: float = 26.0
    pad: float = 8.0
    bar_pad: float = 3.0

    def x(self, t: float) -> float:
        return self.label_w + self.pad + t * self.px_per_s


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _num(v: float) -> str:
    return f"{v:.2f}".rstrip("0").rstrip(".") if not math.isclose(v, round(v)) else str(round(v))


def _row_order(profile: Profile) -> list[str]:
    """Resources in the metrics' channel order (right arm, left arm, head, ...)."""
    order: list[str] = []
    for res in idle_channels(profile).values():
        order.extend(r for r in res if r not in order)
    order.extend(r for r in profile.resources if r not in order)
    return order


def _label_of(rec: ActionRecord) -> str:
    params = rec.params
    if rec.kind in ("pose", "anim", "point") and len(params) >= 2:
        return params[1]
    return params[0] if params else rec.kind


def _details(rec: ActionRecord, by_id: dict[str, ActionRecord]) -> str:
    lines = [f"{rec.action}  [{rec.action_id}]", f"source {rec.source}, agent {rec.agent}"]
    if rec.priority is not None:
        lines[-1] += f", priority {rec.priority}"
    if rec.resources:
        lines.append("resources " + ", ".join(rec.resources))
    if rec.tag_t is not None and rec.source == "scenario" and rec.parent is None:
        lines.append(f"tag at {rec.tag_t:.2f} s")
    if rec.start_t is not None:
        end = f"{rec.end_t:.2f} s" if rec.end_t is not None else "end of trace"
        lines.append(f"runs {rec.start_t:.2f} s → {end}")
    if rec.parent is not None:
        parent = by_id.get(rec.parent)
        lines.append(f"part of {parent.action if parent else rec.parent}")
    if rec.delegate:
        lines.append(f"delegated to {rec.delegate}")
    if rec.delays:
        lines.append(f"delayed at {rec.delays[0]:.2f} s, waiting for {_who(rec.waits_for, by_id)}")
    if rec.outcome == "cancel":
        lines.append(f"cancelled at {rec.end_t:.2f} s by {_who(rec.by, by_id)}")
    elif rec.outcome == "fail":
        lines.append(f"failed at {rec.end_t:.2f} s: {rec.reason or 'actuator failure'}")
    elif rec.outcome == "ignore":
        lines.append(f"ignored: {_who(rec.reason, by_id)}")
    return "\n".join(lines)


def _who(ref: str | None, by_id: dict[str, ActionRecord]) -> str:
    if ref is None:
        return "?"
    other = by_id.get(ref)
    return f"{other.action} [{ref}]" if other is not None else ref


def _speech_words(
    events: Sequence[TraceEvent], text: str | None
) -> tuple[list[tuple[float, str]], list[tuple[float, str, str]]]:
    """(t, word) placements and (t, mark name, tag) marks for the speech row.

    Word times come from word events when the trace has them (``speech_mark`` with a
    ``length``), else they are interpolated by character between the tag marks (whose
    offsets and times the trace has), speech start (offset 0) and speech end.
    """
    marks: list[tuple[float, str, str]] = []
    tag_at_offset: dict[int, list[str]] = {}
    for e in events:
        if e["event"] == "request" and "offset" in e and e.get("source", "scenario") == "scenario":
            tag_at_offset.setdefault(int(e["offset"]), []).append(str(e.get("action", "")))
    anchors: list[tuple[int, float]] = []
    word_events: list[tuple[float, int, int]] = []
    start_t = end_t = None
    for e in events:
        kind = e["event"]
        if kind == "speech_start" and start_t is None:
            start_t = float(e["t"])
            if text is None and isinstance(e.get("text"), str):
                text = str(e["text"])
        elif kind == "speech_end":
            end_t = float(e["t"])
        elif kind == "speech_mark":
            if "length" in e and "offset" in e and "pause" not in e:
                word_events.append((float(e["t"]), int(e["offset"]), int(e["length"])))
                continue
            if "offset" in e:
                off = int(e["offset"])
                anchors.append((off, float(e["t"])))
                tags = tag_at_offset.get(off, [])
                name = e.get("mark", e.get("name", ""))
                marks.append((float(e["t"]), str(name), "; ".join(tags)))
    words: list[tuple[float, str]] = []
    if text is None:
        return words, marks
    if word_events:
        for t, off, length in word_events:
            words.append((t, text[off : off + length]))
        return words, marks
    if start_t is None:
        return words, marks
    anchors.append((0, start_t))
    if end_t is not None:
        anchors.append((len(text), end_t))
    anchors = sorted(set(anchors))
    i = 0
    n = len(text)
    while i < n:
        while i < n and text[i].isspace():
            i += 1
        j = i
        while j < n and not text[j].isspace():
            j += 1
        if j > i:
            words.append((_interpolate(anchors, i), text[i:j]))
        i = j
    return words, marks


def _interpolate(anchors: list[tuple[int, float]], offset: int) -> float:
    prev = anchors[0]
    for a in anchors:
        if a[0] >= offset:
            if a[0] == prev[0]:
                return a[1]
            f = (offset - prev[0]) / (a[0] - prev[0])
            return prev[1] + f * (a[1] - prev[1])
        prev = a
    return anchors[-1][1]


def timeline_svg(
    events: Sequence[TraceEvent],
    profile: Profile,
    *,
    text: str | None = None,
    title: str = "",
    layout: TimelineLayout | None = None,
    uid: str = "tl",
) -> str:
    """One run's timeline as an ``<svg>`` element (embed several in one page with ``uid``)."""
    lay = layout or TimelineLayout()
    events = timed(events)  # the header has no time to draw
    _, t_end = trace_window(events)
    t_end = max(t_end, max((float(e["t"]) for e in events), default=0.0))
    rows = _row_order(profile)
    records = action_records(events)
    by_id = {r.action_id: r for r in records}
    top = lay.pad + (18.0 if title else 0.0)
    speech_y = top
    rows_y = speech_y + lay.speech_h
    row_y = {r: rows_y + i * lay.row_h for i, r in enumerate(rows)}
    axis_y = rows_y + len(rows) * lay.row_h
    width = lay.x(t_end) + lay.pad + 40.0
    height = axis_y + lay.axis_h + lay.pad
    out: list[str] = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="timeline" id="{_e(uid)}" '
        f'width="{width:.0f}" height="{height:.0f}" viewBox="0 0 {width:.0f} {height:.0f}" '
        f'data-px-per-s="{lay.px_per_s}" data-x0="{lay.x(0.0):.2f}" data-t-end="{t_end:.3f}">'
    ]
    if title:
        out.append(f'<text class="title" x="{lay.pad}" y="{lay.pad + 12}">{_e(title)}</text>')

    # background stripes and row labels
    out.append(
        f'<text class="rowlabel" x="{lay.pad}" y="{speech_y + lay.speech_h / 2 + 4:.1f}">speech</text>'
    )
    for i, r in enumerate(rows):
        y = row_y[r]
        cls = "row odd" if i % 2 else "row"
        out.append(
            f'<rect class="{cls}" data-row="{_e(r)}" x="{lay.x(0):.2f}" y="{y:.2f}" '
            f'width="{lay.x(t_end) - lay.x(0):.2f}" height="{lay.row_h}"/>'
        )
        out.append(
            f'<text class="rowlabel" x="{lay.pad}" y="{y + lay.row_h / 2 + 4:.1f}">{_e(r.replace("_", " "))}</text>'
        )

    # speech row: speaking spans, words, tag marks
    for a, b in speech_intervals(events):
        out.append(
            f'<rect class="speaking" x="{lay.x(a):.2f}" y="{speech_y + 2:.2f}" width="{(b - a) * lay.px_per_s:.2f}" '
            f'height="{lay.speech_h - 4:.2f}" data-start="{a:.3f}" data-end="{b:.3f}"><title>speaking {a:.2f}–{b:.2f} s</title></rect>'
        )
    words, marks = _speech_words(events, text)
    for k, (t, word) in enumerate(words):
        y = speech_y + (18 if k % 2 == 0 else 34)
        out.append(
            f'<text class="word" x="{lay.x(t):.2f}" y="{y:.1f}" data-t="{t:.3f}">{_e(word)}<title>{t:.2f} s: {_e(word)}</title></text>'
        )
    for t, name, tags in marks:
        x = lay.x(t)
        out.append(
            f'<g class="mark" data-t="{t:.3f}"><line x1="{x:.2f}" x2="{x:.2f}" y1="{speech_y + lay.speech_h - 10:.2f}" '
            f'y2="{speech_y + lay.speech_h:.2f}"/><title>mark {_e(name)} at {t:.2f} s\n{_e(tags)}</title></g>'
        )

    # action bars, then what must stay visible on top: cuts, waits, markers
    overlay: list[str] = []
    for rec in records:
        has_parts = any(by_id[p].started for p in rec.parts)
        iv = rec.interval(t_end)
        if iv is not None:
            out.extend(_bar(rec, iv, has_parts, row_y, lay, by_id, overlay))
        elif rec.outcome == "ignore" or (rec.delays and not rec.started):
            overlay.extend(_marker(rec, row_y, lay, by_id))
        if rec.delays and rec.started and rec.start_t is not None:
            overlay.extend(_wait(rec, row_y, lay, by_id))
    out.extend(overlay)

    # axis
    out.append(
        f'<line class="axis" x1="{lay.x(0):.2f}" x2="{lay.x(t_end):.2f}" y1="{axis_y:.2f}" y2="{axis_y:.2f}"/>'
    )
    step = 1.0 if lay.px_per_s >= 30 else 5.0
    label_every = 5 if lay.px_per_s < 120 else 1
    n = int(t_end / step) + 1
    for k in range(n):
        t = k * step
        x = lay.x(t)
        major = k % label_every == 0
        out.append(
            f'<line class="tick{" major" if major else ""}" data-t="{t:g}" x1="{x:.2f}" x2="{x:.2f}" '
            f'y1="{axis_y:.2f}" y2="{axis_y + (7 if major else 4):.2f}"/>'
        )
        if major:
            out.append(f'<text class="ticklabel" x="{x:.2f}" y="{axis_y + 19:.2f}">{t:g} s</text>')
    out.append("</svg>")
    return "".join(out)


def _bar(
    rec: ActionRecord,
    iv: tuple[float, float],
    composite: bool,
    row_y: dict[str, float],
    lay: TimelineLayout,
    by_id: dict[str, ActionRecord],
    overlay: list[str],
) -> list[str]:
    a, b = iv
    x, w = lay.x(a), max((b - a) * lay.px_per_s, 0.0)
    colour = SOURCE_COLOURS.get(rec.source, "#555")
    tip = _e(_details(rec, by_id))
    out: list[str] = []
    label = _label_of(rec)
    for res in rec.resources:
        if res not in row_y:
            continue
        y = row_y[res] + lay.bar_pad
        h = lay.row_h - 2 * lay.bar_pad
        data = (
            f'data-action-id="{_e(rec.action_id)}" data-resource="{_e(res)}" '
            f'data-start="{a:.3f}" data-end="{b:.3f}" data-source="{_e(rec.source)}" '
            f'data-outcome="{_e(rec.outcome or "open")}"'
        )
        if composite:
            out.append(
                f'<rect class="composite" x="{x:.2f}" y="{y - 1:.2f}" width="{w:.2f}" height="{h + 2:.2f}" '
                f"{data}><title>{tip}</title></rect>"
            )
            if rec.delegate == res:  # mirror delegation: the other arm points
                overlay.append(
                    f'<text class="mirror" x="{x + w - 3:.2f}" y="{y + h - 4:.2f}" '
                    f'data-action-id="{_e(rec.action_id)}" data-resource="{_e(res)}">⇄ mirror'
                    f"<title>{tip}</title></text>"
                )
            continue
        cls = (
            "bar"
            + (" failed" if rec.outcome == "fail" else "")
            + (" open" if rec.outcome is None else "")
        )
        out.append(
            f'<g class="action"><rect class="{cls}" x="{x:.2f}" y="{y:.2f}" width="{w:.2f}" height="{h:.2f}" '
            f'fill="{colour}" {data}/>'
        )
        if w >= 6.5 * len(label) + 6:
            out.append(
                f'<text class="barlabel" x="{x + 3:.2f}" y="{y + h - 5:.2f}">{_e(label)}</text>'
            )
        out.append(f"<title>{tip}</title></g>")
        if rec.outcome == "cancel":
            xe = lay.x(b)
            overlay.append(
                f'<g class="cut" data-action-id="{_e(rec.action_id)}" data-resource="{_e(res)}" '
                f'data-t="{b:.3f}" data-by="{_e(rec.by or "")}"><path d="M{xe - 4:.2f},{y - 2:.2f} '
                f'L{xe + 4:.2f},{y + h + 2:.2f} M{xe + 4:.2f},{y - 2:.2f} L{xe - 4:.2f},{y + h + 2:.2f}"/>'
                f"<title>{tip}</title></g>"
            )
    return out


def _marker(
    rec: ActionRecord, row_y: dict[str, float], lay: TimelineLayout, by_id: dict[str, ActionRecord]
) -> list[str]:
    t = rec.tag_t if rec.tag_t is not None else 0.0
    x = lay.x(t)
    ignored = rec.outcome == "ignore"
    cls = "ignored" if ignored else "delayed"
    tip = _e(_details(rec, by_id))
    out: list[str] = []
    for res in rec.resources or ():
        if res not in row_y:
            continue
        y = row_y[res] + lay.row_h / 2
        out.append(
            f'<path class="{cls}" d="M{x:.2f},{y - 6:.2f} L{x + 6:.2f},{y + 5:.2f} L{x - 6:.2f},{y + 5:.2f} Z" '
            f'data-action-id="{_e(rec.action_id)}" data-resource="{_e(res)}" data-t="{t:.3f}">'
            f"<title>{tip}</title></path>"
        )
    return out


def _wait(
    rec: ActionRecord, row_y: dict[str, float], lay: TimelineLayout, by_id: dict[str, ActionRecord]
) -> list[str]:
    assert rec.start_t is not None
    t0 = rec.delays[0]
    x0, x1 = lay.x(t0), lay.x(rec.start_t)
    tip = _e(_details(rec, by_id))
    out: list[str] = []
    for res in rec.resources:
        if res not in row_y:
            continue
        y = row_y[res] + lay.row_h - 2
        out.append(
            f'<g class="wait" data-action-id="{_e(rec.action_id)}" data-resource="{_e(res)}" '
            f'data-t="{t0:.3f}" data-start="{rec.start_t:.3f}"><line x1="{x0:.2f}" x2="{x1:.2f}" y1="{y:.2f}" y2="{y:.2f}"/>'
            f'<circle cx="{x0:.2f}" cy="{y:.2f}" r="2.5"/><title>{tip}</title></g>'
        )
    return out


def timeline_css() -> str:
    """The style sheet the timeline SVGs need (include once per page)."""
    return f"""
svg.timeline {{ font: 11px system-ui, -apple-system, 'Segoe UI', sans-serif; background: #fff; }}
svg.timeline .title {{ font-weight: 600; font-size: 13px; }}
svg.timeline .row {{ fill: #f7f7f7; }}
svg.timeline .row.odd {{ fill: #efefef; }}
svg.timeline .rowlabel {{ fill: #333; }}
svg.timeline .speaking {{ fill: #e4eef9; }}
svg.timeline .word {{ fill: #222; font-size: 10.5px; }}
svg.timeline .mark line {{ stroke: #1f4e8c; stroke-width: 2; }}
svg.timeline .bar {{ stroke: #fff; stroke-width: .5; opacity: .92; }}
svg.timeline .bar.failed {{ stroke: {_CUT}; stroke-width: 2; }}
svg.timeline .bar.open {{ stroke-dasharray: 3 2; stroke: #333; }}
svg.timeline .composite {{ fill: none; stroke: #1f2f4c; stroke-width: 1.2; stroke-dasharray: 4 2; }}
svg.timeline .mirror {{ fill: #fff; font-size: 10px; font-weight: 600; text-anchor: end; }}
svg.timeline .barlabel {{ fill: #fff; font-size: 10px; pointer-events: none; }}
svg.timeline .cut path {{ stroke: {_CUT}; stroke-width: 2.4; fill: none; }}
svg.timeline .ignored {{ fill: {_IGNORED}; stroke: #fff; }}
svg.timeline .delayed {{ fill: {_DELAYED}; stroke: #fff; }}
svg.timeline .wait line {{ stroke: {_DELAYED}; stroke-width: 2; stroke-dasharray: 3 2; }}
svg.timeline .wait circle {{ fill: {_DELAYED}; }}
svg.timeline .axis, svg.timeline .tick {{ stroke: #444; }}
svg.timeline .ticklabel {{ fill: #444; text-anchor: middle; }}
.tl-scroll {{ overflow-x: auto; border: 1px solid #ddd; margin: 6px 0 14px; }}
.legend {{ font: 12px system-ui, sans-serif; display: flex; flex-wrap: wrap; gap: 14px; margin: 6px 0; }}
.legend span {{ display: inline-flex; align-items: center; gap: 5px; }}
.legend i {{ display: inline-block; width: 18px; height: 11px; border-radius: 2px; }}
"""


def legend_html() -> str:
    """A legend for the colours and marks (HTML)."""
    items = [f'<span><i style="background:{c}"></i>{s}</span>' for s, c in SOURCE_COLOURS.items()]
    items += [
        '<span><i style="border:1.5px dashed #1f2f4c;background:none"></i>composite (exh)</span>',
        "<span><b>⇄</b>mirror arm (delegated)</span>",
        f'<span><b style="color:{_CUT}">✕</b>cancelled here</span>',
        f'<span><b style="color:{_IGNORED}">▲</b>tag ignored</span>',
        f'<span><b style="color:{_DELAYED}">┄</b>tag delayed (wait → start)</span>',
        '<span><i style="background:#e4eef9"></i>speaking</span>',
        '<span><i style="background:#1f4e8c;width:3px"></i>tag mark</span>',
    ]
    return '<div class="legend">' + "".join(items) + "</div>"


def render_timeline(
    events: Sequence[TraceEvent],
    profile: Profile,
    *,
    title: str = "mentorguide timeline",
    text: str | None = None,
    layout: TimelineLayout | None = None,
) -> str:
    """A complete, self-contained HTML page with one run's timeline."""
    svg = timeline_svg(events, profile, text=text, layout=layout)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(title)}</title><style>body{{margin:16px;font:13px system-ui,sans-serif}}"
        f"{timeline_css()}</style></head><body>"
        f'<h1 style="font-size:16px">{_e(title)}</h1>{legend_html()}'
        f'<div class="tl-scroll">{svg}</div>'
        '<p style="color:#666">Hover a bar or marker for details. Time in seconds since the '
        "scenario clock started.</p></body></html>\n"
    )


def write_timeline(
    events: Sequence[TraceEvent],
    path: str | Path,
    profile: Profile,
    *,
    title: str = "mentorguide timeline",
    text: str | None = None,
) -> Path:
    """Write :func:`render_timeline` to ``path`` (parents created); returns the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(render_timeline(events, profile, title=title, text=text), encoding="utf-8")
    return target
