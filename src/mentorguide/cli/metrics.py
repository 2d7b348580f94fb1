"""``mentorguide metrics TRACE.jsonl``: the paper's Table 3 metrics of recorded runs.

``--json`` prints one object of one shape, however many traces are given::

    {"traces": [ENTRY, ...]}     # one entry per TRACE argument, in order

    ENTRY of a scenario trace:
    {"trace": PATH, "kind": "scenario", "header": {...} | null,
     "duration_s": ..., "interrupted": 0, ... (every METRIC key), "tags": 3,
     "speech_s": ..., "by_source": {...}}

    ENTRY of a tour trace (SPEC §10):
    {"trace": PATH, "kind": "tour", "header": {...} | null,
     "tour": {...}, "exhibits": [...], "whole": {...}}

Counts are integers everywhere (``INT_KEYS``); times and percentages are floats.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from mentorguide.cli._common import add_profile_args, fail
from mentorguide.errors import MentorguideError, TraceError

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "metrics",
        help="compute the experiment's metrics from trace files",
        description=(
            "Compute duration, interrupted actions, action counts, idle time per "
            "resource, silent animation, ignored/delayed tags and cue latency from "
            "one or more JSONL traces (SPEC §7). Definitions: docs/experiment.md."
        ),
    )
    parser.add_argument("traces", nargs="+", type=Path, metavar="TRACE.jsonl")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument(
        "--timeline",
        type=Path,
        default=None,
        metavar="OUT.html",
        help="also draw the (first) trace as a self-contained HTML timeline",
    )
    add_profile_args(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from mentorguide.experiment.metrics import compute_metrics, metric_label
    from mentorguide.profile import load_profile
    from mentorguide.trace import header, read_trace, timed

    try:
        from mentorguide.guide.report import is_tour_trace, tour_metrics

        profile = load_profile(args.profile)
        runs = []
        tours: list[tuple[Path, list[dict[str, Any]], dict[str, Any]]] = []
        entries: list[dict[str, Any]] = []
        for path in args.traces:
            try:
                events = read_trace(path)
            except UnicodeDecodeError as exc:
                raise ValueError(f"{path}: not UTF-8 text ({exc.reason})") from exc
            if not timed(events):
                raise ValueError(f"{path}: the file holds no trace events")
            head = header(events)
            if is_tour_trace(events):
                tm = tour_metrics(events, profile)
                tours.append((path, events, tm))
                entries.append({"trace": str(path), "kind": "tour", "header": head, **tm})
                continue
            m = compute_metrics(events, profile)
            runs.append((path, events, m))
            entries.append({"trace": str(path), "kind": "scenario", "header": head, **m.to_json()})
    except TraceError as exc:  # read_trace names file and line
        return _not_a_trace(exc)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    except ValueError as exc:
        return _not_a_trace(exc)
    if args.json:
        print(json.dumps({"traces": entries}, indent=2, ensure_ascii=False))
        if args.timeline is None:
            return 0
    for path, _, tm in tours:
        if not args.json:
            _tour(path, tm)
    if args.timeline is not None and runs:
        from mentorguide.experiment.timeline_html import write_timeline

        path, events, _ = runs[0]
        try:
            out = write_timeline(events, args.timeline, profile, title=path.name)
        except OSError as exc:
            return fail(exc)
        print(f"timeline written to {out}", file=sys.stderr)
    if args.json or not runs:
        return 0
    keys = list(runs[0][2].as_dict())
    width = max(len(metric_label(k)) for k in keys)
    names = [p.name.removesuffix(".jsonl")[:40] for p, _, _ in runs]
    col = max(10, *(len(n) for n in names))
    top = "".join(f"  {n:>{col}}" for n in names)
    print(f"{'metric':<{width}}{top}")
    for k in keys:
        cells = "".join(f"  {_fmt(m.as_dict()[k]):>{col}}" for _, _, m in runs)
        print(f"{metric_label(k):<{width}}{cells}")
    return 0


def _tour(path: Path, m: dict[str, Any]) -> None:
    """A tour trace (SPEC §10): metrics per exhibit visit and for the whole tour."""
    from mentorguide.experiment.metrics import metric_label

    t = m["tour"]
    print(
        f"{path.name}: tour {t['reason']}, {t['duration']} s; presented {t['presented']}, "
        f"skipped {t['skipped']}, failed {t['failed']}, repeated {t['repeated']}; "
        f"navigation {t['navigation_s']:.1f} s ({t['navigation_failures']} failed moves); "
        f"{t['operator_commands']} operator commands"
    )
    columns = [(x["exhibit"][:14], x) for x in m["exhibits"]] + [("tour", m["whole"])]
    keys = [k for k, v in m["whole"].items() if isinstance(v, int | float)]
    width = max(len(metric_label(k)) for k in keys)
    col = max(8, *(len(n) for n, _ in columns))
    print(f"{'metric':<{width}}" + "".join(f"  {n:>{col}}" for n, _ in columns))
    for k in keys:
        cells = "".join(f"  {_fmt(float(x.get(k, 0.0))):>{col}}" for _, x in columns)
        print(f"{metric_label(k):<{width}}{cells}")


def _not_a_trace(exc: ValueError) -> int:
    print(
        f"mentorguide: error: {exc}; expected a JSONL trace, one event per line, as "
        "written by `mentorguide play FILE --trace OUT.jsonl`",
        file=sys.stderr,
    )
    return 2


def _fmt(value: float) -> str:
    return f"{value:.0f}" if float(value).is_integer() else f"{value:.2f}"
