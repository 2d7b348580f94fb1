"""The experiment's outputs for people: Table 3 as text, and a self-contained HTML report.

:func:`format_table` prints the paper's layout (metric, baseline, multi-agent, relative
change %) with the spread over seeds; :func:`render_report` adds a chart of the same
table and, per exhibit, both systems' timelines one above the other. No scripts and no
network: the report opens offline.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

from mentorguide.experiment.metrics import metric_label, metric_sense
from mentorguide.experiment.runner import (
    SYSTEMS,
    ExperimentResult,
    RunResult,
    System,
    relative_change,
)
from mentorguide.experiment.timeline_html import (
    TimelineLayout,
    legend_html,
    timeline_css,
    timeline_svg,
)
from mentorguide.profile import Profile

__all__ = [
    "SYSTEM_TITLES",
    "format_ablation",
    "format_sources",
    "format_table",
    "render_report",
    "write_report",
]

SYSTEM_TITLES: dict[System, str] = {
    "baseline": "Baseline system",
    "multiagent": "Multi-agent system",
}

_COLOURS: dict[System, str] = {"baseline": "#8da0cb", "multiagent": "#fc8d62"}
_ARROW = {"up": "↑", "down": "↓", "": ""}


def _fmt(v: float) -> str:
    if math.isnan(v):
        return "–"
    return f"{v:.2f}"


def _change(v: float | None) -> str:
    return "n/a" if v is None else f"{v:+.1f}"


def _better(key: str, change: float | None) -> bool | None:
    sense = metric_sense(key)
    if change is None or not sense or change == 0:
        return None
    return (change > 0) == (sense == "up")


def format_table(result: ExperimentResult) -> str:
    """Table 3 as monospaced text: metric, baseline, multi-agent (mean ± sd), change %."""
    means = {s: result.mean(s) for s in SYSTEMS}
    sds = {s: result.spread(s) for s in SYSTEMS}
    change = result.relative_change()
    rows = [("Metric, unit", "Baseline", "Multi-agent", "Change, %")]
    spread = len(result.seeds) > 1  # one seed has no spread to show
    for k in result.keys:
        label = f"{metric_label(k)} {_ARROW[metric_sense(k)]}".rstrip()
        cells = [_fmt(means[s][k]) + (f" ± {_fmt(sds[s][k])}" if spread else "") for s in SYSTEMS]
        rows.append((label, cells[0], cells[1], _change(change[k])))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    lines = []
    for n, r in enumerate(rows):
        lines.append(
            f"{r[0]:<{widths[0]}}  {r[1]:>{widths[1]}}  {r[2]:>{widths[2]}}  {r[3]:>{widths[3]}}"
        )
        if n == 0:
            lines.append("-" * len(lines[0]))
    runs = len(result.runs)
    how = (
        "mean over all runs ± sd over seeds of the per-seed mean"
        if spread
        else "mean over the scenarios; one seed, so no spread"
    )
    lines.append(
        f"({_count(len(result.exhibits), 'scenario')} × {_count(len(result.seeds), 'seed')} × "
        f"2 systems = {_count(runs, 'run')}; {how})"
    )
    return "\n".join(lines)


def _count(n: int, noun: str) -> str:
    """``1 seed``, ``5 seeds``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def format_ablation(together: ExperimentResult, sequential: ExperimentResult) -> str:
    """Table 3 both ways (``--ablate same_instant``): the multi-agent system with rule 6
    (requests of one instant decided together) and one by one, the rule's effect
    (together vs one by one, %) and each against the baseline (which decides one by one
    either way)."""
    base = together.mean("baseline")
    new = together.mean("multiagent")
    old_rule = sequential.mean("multiagent")
    rows = [
        (
            "Metric, unit",
            "Baseline",
            "Multi-agent, rule 6",
            "Multi-agent, one by one",
            "Rule 6 effect, %",
            "Change (rule 6), %",
            "Change (one by one), %",
        )
    ]
    for k in together.keys:
        label = f"{metric_label(k)} {_ARROW[metric_sense(k)]}".rstrip()
        rows.append(
            (
                label,
                _fmt(base[k]),
                _fmt(new[k]),
                _fmt(old_rule[k]),
                _change(relative_change(old_rule[k], new[k])),
                _change(relative_change(base[k], new[k])),
                _change(relative_change(base[k], old_rule[k])),
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for n, r in enumerate(rows):
        cells = [f"{r[0]:<{widths[0]}}"] + [
            f"{c:>{w}}" for c, w in zip(r[1:], widths[1:], strict=True)
        ]
        lines.append("  ".join(cells))
        if n == 0:
            lines.append("-" * len(lines[0]))
    lines.append(
        f"(same_instant ablation: {_count(len(together.exhibits), 'scenario')} × "
        f"{_count(len(together.seeds), 'seed')}; rule 6 effect = (rule 6 − one by one) / "
        "one by one)"
    )
    return "\n".join(lines)


def format_sources(result: ExperimentResult) -> str:
    """Where each scenario came from, one line per exhibit and system."""
    lines = ["scenarios:"]
    for exhibit in result.exhibits:
        for system in SYSTEMS:
            src = result.sources.get(exhibit, {}).get(system)
            if src is None:
                continue
            origin = str(src.get("origin"))
            where = f" ({src['path']})" if src.get("path") else ""
            if origin == "corpus":
                what = "hand-written"
            else:
                verb = "generated" if origin == "generated" else "from the store, generated"
                what = f"{verb} by {src.get('generator')}"
                if src.get("conflicts_after") is not None:
                    what += f", {src['conflicts_after']} predicted conflict(s) left"
            lines.append(f"  {exhibit} {system}: {what}{where}")
    return "\n".join(lines)


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _table_html(result: ExperimentResult) -> str:
    means = {s: result.mean(s) for s in SYSTEMS}
    sds = {s: result.spread(s) for s in SYSTEMS}
    change = result.relative_change()
    out = [
        '<table class="t3"><thead><tr><th>Metric, unit</th><th>Baseline system</th>'
        "<th>Multi-agent system</th><th>Relative change, %</th></tr></thead><tbody>"
    ]
    for k in result.keys:
        better = _better(k, change[k])
        cls = "num" if better is None else ("num good" if better else "num bad")
        out.append(
            f"<tr><td>{_e(metric_label(k))} {_ARROW[metric_sense(k)]}</td>"
            + "".join(
                f'<td class="num">{_fmt(means[s][k])}'
                + (f' <span class="sd">± {_fmt(sds[s][k])}</span>' if len(result.seeds) > 1 else "")
                + "</td>"
                for s in SYSTEMS
            )
            + f'<td class="{cls}">{_change(change[k])}</td></tr>'
        )
    out.append("</tbody></table>")
    return "".join(out)


def _chart_svg(result: ExperimentResult) -> str:
    """Grouped horizontal bars per metric, each row scaled to its own maximum."""
    means = {s: result.mean(s) for s in SYSTEMS}
    sds = {s: result.spread(s) for s in SYSTEMS}
    label_w, bar_w, row_h, bar_h = 280.0, 420.0, 34.0, 12.0
    width = label_w + bar_w + 90.0
    height = 30.0 + row_h * len(result.keys)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="chart" width="{width:.0f}" '
        f'height="{height:.0f}" viewBox="0 0 {width:.0f} {height:.0f}">'
    ]
    for i, s in enumerate(SYSTEMS):
        x = label_w + i * 170
        out.append(
            f'<rect x="{x}" y="6" width="14" height="10" fill="{_COLOURS[s]}"/>'
            f'<text x="{x + 19}" y="15">{_e(SYSTEM_TITLES[s])}</text>'
        )
    for n, k in enumerate(result.keys):
        y = 28.0 + n * row_h
        top = max(
            (abs(means[s][k]) + sds[s][k] for s in SYSTEMS if not math.isnan(means[s][k])),
            default=0.0,
        )
        scale = bar_w / top if top > 0 else 0.0
        out.append(
            f'<text class="clabel" x="{label_w - 8}" y="{y + bar_h + 3:.1f}">{_e(metric_label(k))}</text>'
        )
        for i, s in enumerate(SYSTEMS):
            v = means[s][k]
            if math.isnan(v):
                continue
            by = y + i * (bar_h + 2)
            w = abs(v) * scale
            out.append(
                f'<rect x="{label_w}" y="{by:.1f}" width="{w:.1f}" height="{bar_h}" fill="{_COLOURS[s]}" '
                f'data-metric="{_e(k)}" data-system="{s}" data-value="{v:.4f}">'
                f"<title>{_e(SYSTEM_TITLES[s])}: {_fmt(v)}"
                + (f" ± {_fmt(sds[s][k])}" if len(result.seeds) > 1 else "")
                + "</title></rect>"
            )
            sd = sds[s][k] * scale
            if sd > 0.5:
                cy = by + bar_h / 2
                out.append(
                    f'<line class="whisker" x1="{label_w + w - sd:.1f}" x2="{label_w + w + sd:.1f}" '
                    f'y1="{cy:.1f}" y2="{cy:.1f}"/>'
                )
            out.append(
                f'<text class="cval" x="{label_w + w + 5:.1f}" y="{by + bar_h - 2:.1f}">{_fmt(v)}</text>'
            )
    out.append("</svg>")
    return "".join(out)


def _exhibit_section(
    result: ExperimentResult, exhibit: str, profile: Profile, layout: TimelineLayout
) -> str:
    seed = result.seeds[0]
    parts = [f'<section><h2 id="{_e(exhibit)}">{_e(exhibit)}</h2>']
    runs: dict[System, RunResult] = {}
    for s in SYSTEMS:
        found = [r for r in result.of(s, exhibit) if r.seed == seed]
        if found:
            runs[s] = found[0]
    if not runs:
        return ""
    keys = [
        "duration_s",
        "interrupted",
        "total_actions",
        "idle_right_arm_pct",
        "idle_left_arm_pct",
        "silent_animation_s",
        "ignored",
        "delayed",
    ]
    keys = [k for k in keys if k in result.keys]
    means = {s: result.mean(s, exhibit) for s in SYSTEMS}
    parts.append('<table class="small"><tr><th></th>')
    parts.extend(f"<th>{_e(metric_label(k))}</th>" for k in keys)
    parts.append("</tr>")
    for s in SYSTEMS:
        parts.append(f"<tr><td>{_e(SYSTEM_TITLES[s])}</td>")
        parts.extend(f'<td class="num">{_fmt(means[s][k])}</td>' for k in keys)
        parts.append("</tr>")
    parts.append("</table>")
    for s, run in runs.items():
        diag = f", {run.diagnostics} diagnostics ({run.dropped} dropped)" if run.diagnostics else ""
        problems = (
            f' <span class="bad">{len(run.problems)} invariant problem(s)</span>'
            if run.problems
            else ""
        )
        parts.append(f"<h3>{_e(SYSTEM_TITLES[s])} — seed {seed}{_e(diag)}{problems}</h3>")
        svg = timeline_svg(
            list(run.events), profile, text=run.text or None, layout=layout, uid=f"{exhibit}-{s}"
        )
        parts.append(f'<div class="tl-scroll">{svg}</div>')
    parts.append("</section>")
    return "".join(parts)


_CSS = """
body { margin: 18px 22px; font: 13px system-ui, -apple-system, 'Segoe UI', sans-serif; color: #222; }
h1 { font-size: 20px; } h2 { font-size: 16px; margin-top: 28px; } h3 { font-size: 13px; margin: 10px 0 2px; }
table.t3, table.small { border-collapse: collapse; margin: 8px 0 16px; }
table.t3 th, table.t3 td, table.small th, table.small td { border-bottom: 1px solid #ddd; padding: 4px 10px; }
table.t3 th, table.small th { text-align: left; background: #f3f3f3; }
table.small th { font-weight: 500; font-size: 11px; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.sd { color: #888; font-size: 11px; }
.good { color: #1a7f37; font-weight: 600; } .bad { color: #c62828; font-weight: 600; }
svg.chart { font: 11px system-ui, sans-serif; }
svg.chart .clabel { text-anchor: end; fill: #333; }
svg.chart .cval { fill: #333; }
svg.chart .whisker { stroke: #333; stroke-width: 1.2; }
nav a { margin-right: 10px; }
.note { color: #666; max-width: 900px; }
"""


def render_report(
    result: ExperimentResult,
    profile: Profile,
    *,
    title: str = "mentorguide experiment: baseline vs multi-agent (paper, Table 3)",
    corpus_name: str = "",
) -> str:
    """The whole report as one self-contained HTML page."""
    layout = TimelineLayout(px_per_s=60.0)
    problems = result.problems()
    head = (
        f"<p>{len(result.exhibits)} scenarios{' of ' + _e(corpus_name) if corpus_name else ''}, "
        f"seed{'s' * (len(result.seeds) != 1)} {', '.join(str(s) for s in result.seeds)}, "
        f"{_count(len(result.runs), 'run')} in virtual time "
        f"on the simulated {_e(profile.name)} ({result.wall_s:.2f} s wall). "
        "Relative change = (new − old) / old × 100; green: better in the paper's direction. "
        f"{'All traces satisfy the SPEC invariants.' if not problems else ''}</p>"
    )
    if problems:
        head += (
            '<p class="bad">Invariant problems:</p><ul>'
            + "".join(f"<li>{_e(p)}</li>" for p in problems[:50])
            + "</ul>"
        )
    nav = "<nav>" + "".join(f'<a href="#{_e(e)}">{_e(e)}</a>' for e in result.exhibits) + "</nav>"
    sections = "".join(_exhibit_section(result, e, profile, layout) for e in result.exhibits)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(title)}</title><style>{_CSS}{timeline_css()}</style></head><body>"
        f"<h1>{_e(title)}</h1>{head}<h2>Average metrics for each system</h2>"
        f"{_table_html(result)}{_chart_svg(result)}"
        '<p class="note">Each chart row is scaled to its own largest value; whiskers: ± sd over '
        "seeds. Definitions of every metric: docs/experiment.md.</p>"
        f"{_sources_html(result)}"
        f"<h2>Timelines, both systems one above the other</h2>{legend_html()}{nav}{sections}"
        "</body></html>\n"
    )


def _sources_html(result: ExperimentResult) -> str:
    """Where each scenario came from (when the run knows)."""
    if not result.sources:
        return ""
    lines = format_sources(result).splitlines()[1:]
    items = "".join(f"<li>{_e(line.strip())}</li>" for line in lines)
    return f"<h2>Where the scenarios came from</h2><ul>{items}</ul>"


def write_report(
    result: ExperimentResult, profile: Profile, out: str | Path, *, corpus_name: str = ""
) -> Path:
    """Write ``report.html`` and ``table.txt`` into ``out``; returns the report's path."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    table = format_table(result)
    if result.sources:
        table += "\n\n" + format_sources(result)
    (folder / "table.txt").write_text(table + "\n", encoding="utf-8")
    path = folder / "report.html"
    path.write_text(render_report(result, profile, corpus_name=corpus_name), encoding="utf-8")
    return path
