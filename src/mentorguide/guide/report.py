"""Reading a tour trace (SPEC §10): its scenarios one by one, metrics per exhibit and for
the whole tour, and the tour's timeline pictures.

A tour trace holds tour events and, for each scenario played (intro, exhibits, apologies,
outro), that scenario's events carrying ``exhibit`` and ``scenario`` (its number).
:func:`split_tour_trace` gives each scenario's events alone, which is what the scenario
tools (metrics, ``check_trace``, the timeline) read.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mentorguide.profile import Profile
from mentorguide.trace import HEADER, TOUR_EVENT_KINDS, TraceEvent, timed

__all__ = [
    "TOUR_EVENTS",
    "TourPart",
    "is_tour_trace",
    "render_tour_timeline",
    "split_tour_trace",
    "tour_metrics",
    "write_tour_timelines",
]

TOUR_EVENTS: frozenset[str] = TOUR_EVENT_KINDS | {HEADER}
"""Events of no one scenario: the header and the tour's own (SPEC §10)."""


@dataclass(frozen=True)
class TourPart:
    """One scenario of a tour: its number, the exhibit (or ``intro``/``outro``), events."""

    number: int
    exhibit: str
    events: list[TraceEvent]


def is_tour_trace(events: Sequence[TraceEvent]) -> bool:
    return any(e.get("event") == "tour_start" for e in events)


def split_tour_trace(events: Sequence[TraceEvent]) -> list[TourPart]:
    """Each scenario's own events, in the order they were played."""
    parts: dict[int, TourPart] = {}
    for e in events:
        n = e.get("scenario")
        if not isinstance(n, int) or e.get("event") in TOUR_EVENTS:
            continue
        part = parts.get(n)
        if part is None:
            part = parts[n] = TourPart(n, str(e.get("exhibit", "")), [])
        part.events.append(e)
    return [parts[n] for n in sorted(parts)]


def tour_metrics(events: Sequence[TraceEvent], profile: Profile) -> dict[str, Any]:
    """Metrics (SPEC §7) per exhibit visit and for the whole tour, plus the tour's own
    numbers (outcomes, navigation time, operator commands)."""
    from mentorguide.experiment.metrics import COUNT_KEYS, compute_metrics

    exhibits: list[dict[str, Any]] = []
    runs = []
    for part in split_tour_trace(events):
        if not any(e["event"] == "speech_start" for e in part.events):
            continue
        metrics = compute_metrics(part.events, profile)
        runs.append(metrics)
        exhibits.append(
            {"exhibit": part.exhibit, "scenario": part.number, **_ints(metrics.to_json())}
        )
    nav = [e for e in events if e.get("event") in ("nav_done", "nav_fail")]
    done = [e for e in events if e.get("event") == "exhibit_done"]
    end = next((e for e in events if e.get("event") == "tour_done"), None)
    start = next((e for e in events if e.get("event") == "tour_start"), None)
    whole: dict[str, Any] = {}
    if runs:
        total = sum(m.duration_s for m in runs) or 1.0
        for key in (*COUNT_KEYS[1:], "ignored", "delayed", "tags"):  # the counts, in order
            whole[key] = int(sum(getattr(m, key) for m in runs))
        for key in ("duration_s", "silent_animation_s", "speech_s"):
            whole[key] = round(sum(float(getattr(m, key)) for m in runs), 6)
        for channel in runs[0].idle_pct:  # idle time: weighted by each scenario's duration
            whole[f"idle_{channel}_pct"] = round(
                sum(m.idle_pct.get(channel, 0.0) * m.duration_s for m in runs) / total, 6
            )
        delayed = sum(m.delayed for m in runs)
        whole["mean_delay_s"] = (
            round(sum(m.mean_delay_s * m.delayed for m in runs) / delayed, 6) if delayed else 0.0
        )
        tags = sum(m.tags for m in runs)
        whole["cue_latency_s"] = (
            round(sum(m.cue_latency_s * m.tags for m in runs) / tags, 6) if tags else 0.0
        )
    return {
        "tour": {
            "reason": end.get("reason") if end else None,
            "duration": round(float(end["t"]) - float(start["t"]), 6) if end and start else None,
            "presented": sum(1 for e in done if e.get("outcome") == "presented"),
            "skipped": sum(1 for e in done if e.get("outcome") == "skipped"),
            "failed": sum(1 for e in done if e.get("outcome") == "failed"),
            "repeated": sum(1 for e in done if e.get("outcome") == "repeated"),
            "navigation_s": round(sum(float(e.get("duration", 0.0)) for e in nav), 6),
            "navigation_failures": sum(
                1 for e in nav if e["event"] == "nav_fail" and e.get("reason") != "cancelled"
            ),
            "operator_commands": sum(1 for e in events if e.get("event") == "operator"),
        },
        "whole": whole,
        "exhibits": exhibits,
    }


def _ints(values: dict[str, Any]) -> dict[str, Any]:
    """Counts as integers (SPEC §7: counts are integers in every output)."""
    from mentorguide.experiment.metrics import INT_KEYS

    return {k: int(v) if k in INT_KEYS and isinstance(v, float) else v for k, v in values.items()}


_OUTCOME_COLOUR = {
    "presented": "#3b7d3b",
    "skipped": "#b07a18",
    "failed": "#b03030",
    "repeated": "#6a4fa0",
}


def render_tour_timeline(
    events: Sequence[TraceEvent],
    *,
    title: str = "mentorguide tour",
    links: dict[int, str] | None = None,
) -> str:
    """The whole tour on one page: the base's moves, each exhibit visit (coloured by
    outcome, linking to its own timeline), speech, pauses and operator commands."""
    events = timed(events)  # the header has no time
    t_end = max((float(e["t"]) for e in events), default=1.0) or 1.0
    width, left = 1200.0, 90.0

    def x(t: float) -> float:
        return left + (width - left - 10) * t / t_end

    rows = {"base": 30, "exhibit": 70, "speech": 110, "operator": 150}
    out: list[str] = []
    for name, y in rows.items():
        out.append(f'<text x="4" y="{y + 14}" class="lbl">{name}</text>')
        out.append(f'<line x1="{left}" x2="{width}" y1="{y + 24}" y2="{y + 24}" stroke="#ddd"/>')
    starts: dict[str, TraceEvent] = {}
    speech_start: dict[int, float] = {}
    visit_start: TraceEvent | None = None
    for e in events:
        kind = e.get("event")
        t = float(e.get("t", 0.0))
        if kind == "nav_start":
            starts[str(e.get("exhibit"))] = e
        elif kind in ("nav_done", "nav_fail"):
            s = starts.pop(str(e.get("exhibit")), None)
            if s is not None:
                colour = "#2f6db5" if kind == "nav_done" else "#b03030"
                t0 = float(s["t"])
                tip = f"navigate to {s.get('exhibit')} {s.get('goal')}: {kind} after {t - t0:.1f} s"
                out.append(
                    f'<rect class="nav" data-exhibit="{html.escape(str(s.get("exhibit")))}" '
                    f'data-start="{t0}" data-end="{t}" x="{x(t0):.1f}" y="{rows["base"]}" '
                    f'width="{max(1.0, x(t) - x(t0)):.1f}" height="24" fill="{colour}">'
                    f"<title>{html.escape(tip)}</title></rect>"
                )
        elif kind == "exhibit_start":
            visit_start = e
        elif kind == "exhibit_done" and visit_start is not None:
            t0 = float(visit_start["t"])
            outcome = str(e.get("outcome"))
            tip = f"{e.get('exhibit')}: {outcome}" + (
                f" ({e.get('reason')})" if e.get("reason") else ""
            )
            out.append(
                f'<rect class="visit" data-outcome="{outcome}" x="{x(t0):.1f}" y="{rows["exhibit"]}" '
                f'width="{max(1.0, x(t) - x(t0)):.1f}" height="24" '
                f'fill="{_OUTCOME_COLOUR.get(outcome, "#888")}"><title>{html.escape(tip)}</title></rect>'
                f'<text x="{x(t0) + 3:.1f}" y="{rows["exhibit"] + 16}" class="in">'
                f"{html.escape(str(e.get('exhibit')))}</text>"
            )
            visit_start = None
        elif kind == "speech_start" and isinstance(e.get("scenario"), int):
            speech_start[int(e["scenario"])] = t
        elif kind == "done" and isinstance(e.get("scenario"), int):
            n = int(e["scenario"])
            t0 = speech_start.pop(n, t)
            label = html.escape(str(e.get("exhibit")))
            href = (links or {}).get(n)
            rect = (
                f'<rect class="speech" x="{x(t0):.1f}" y="{rows["speech"]}" '
                f'width="{max(1.0, x(t) - x(t0)):.1f}" height="24" fill="#e4eef9" stroke="#9bb8db">'
                f"<title>scenario {n} ({label}): {t0:.1f}–{t:.1f} s</title></rect>"
            )
            out.append(f'<a href="{html.escape(href)}">{rect}</a>' if href else rect)
        elif kind in ("pause", "resume"):
            out.append(
                f'<text x="{x(t):.1f}" y="{rows["speech"] - 2}" class="mk">{"‖" if kind == "pause" else "▶"}'
                f"<title>{kind} at {t:.1f} s</title></text>"
            )
        elif kind == "operator":
            tip = f"{e.get('command')} ({e.get('source')}) → {e.get('result')} at {t:.1f} s"
            out.append(
                f'<path class="op" d="M{x(t):.1f},{rows["operator"]} l5,12 l-10,0 z" fill="#444">'
                f"<title>{html.escape(tip)}</title></path>"
            )
    svg = (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="190" '
        f'viewBox="0 0 {width} 190">{"".join(out)}</svg>'
    )
    legend = " ".join(
        f'<span style="color:{c}">■ {name}</span>' for name, c in _OUTCOME_COLOUR.items()
    )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>body{{margin:16px;font:13px system-ui,sans-serif}}"
        ".lbl{font:12px system-ui}.in{font:11px system-ui;fill:#fff}.mk{font:14px system-ui}"
        "</style></head><body>"
        f'<h1 style="font-size:16px">{html.escape(title)}</h1>'
        f'<p><span style="color:#2f6db5">■ navigation</span> <span style="color:#b03030">■ '
        f"navigation failed</span> {legend} ▲ operator command; ‖ pause ▶ resume. Click a speech "
        f"bar for that scenario's timeline. Time in seconds since the tour started "
        f"(0–{t_end:.1f} s).</p>{svg}</body></html>\n"
    )


def write_tour_timelines(
    events: Sequence[TraceEvent],
    folder: str | Path,
    profile: Profile,
    *,
    title: str = "mentorguide tour",
) -> list[Path]:
    """``index.html`` (the whole tour) and one timeline per scenario in ``folder``."""
    from mentorguide.experiment.timeline_html import write_timeline

    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    links: dict[int, str] = {}
    for part in split_tour_trace(events):
        if not any(e["event"] == "speech_start" for e in part.events):
            continue
        name = f"{part.number:02d}_{part.exhibit}.html"
        written.append(
            write_timeline(
                part.events,
                root / name,
                profile,
                title=f"{title}: {part.exhibit} (scenario {part.number})",
            )
        )
        links[part.number] = name
    index = root / "index.html"
    index.write_text(render_tour_timeline(events, title=title, links=links), encoding="utf-8")
    return [index, *written]
