"""``mentorguide export TRACE --to OUT``: a trace as MCAP, rosbag2, ELAN or CSV.

The format comes from ``--format`` or the output's extension (``.mcap``, ``.eaf``,
``.csv``; a name without extension is a rosbag2 folder). Reference: docs/export.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mentorguide._files import check_regular_file
from mentorguide.cli._common import fail
from mentorguide.errors import MentorguideError, TraceError

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from mentorguide.export import FORMATS

    parser = subparsers.add_parser(
        "export",
        help="write a trace as MCAP (Foxglove), rosbag2, ELAN (.eaf) or CSV",
        description=(
            "Export a scenario or tour trace for Foxglove (MCAP), ROS 2 (rosbag2 folder), "
            "ELAN (EAF 3.0) or a spreadsheet (CSV of action intervals). MCAP and rosbag2 "
            "need the export extra: pip install 'mentorguide[export]'. "
            "Reference: docs/export.md."
        ),
    )
    parser.add_argument("trace", metavar="TRACE", type=Path, help="trace file (JSONL)")
    parser.add_argument(
        "--to", dest="out", metavar="OUT", type=Path, required=True, help="output file or folder"
    )
    parser.add_argument(
        "--format",
        choices=tuple(FORMATS),
        default=None,
        help="mcap, rosbag2, eaf or csv (default: from OUT's extension; none: rosbag2)",
    )
    parser.add_argument(
        "--tour",
        type=Path,
        default=None,
        help="tour TOML placing exhibits and listeners (default: the bundled tour)",
    )
    parser.add_argument(
        "--start",
        default=None,
        metavar="TIME",
        help="wall-clock time of trace time 0 (Unix seconds or ISO 8601), to line the "
        "recording up with video; default: the header's, else the epoch",
    )
    parser.add_argument(
        "--media", type=Path, default=None, help="ELAN: link this video or audio file"
    )
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from mentorguide.export import detect_format, export_trace
    from mentorguide.player.session import default_tour
    from mentorguide.tour import load_tour
    from mentorguide.trace import read_trace

    path: Path = args.trace
    try:  # a folder, a device or a FIFO is named, never opened
        check_regular_file(
            path,
            what="trace",
            error=TraceError,
            hint="written by `mentorguide play … --trace T.jsonl`, or tour/demo",
        )
    except TraceError as exc:
        print(f"mentorguide export: error: {exc}", file=sys.stderr)
        return 2
    try:
        fmt = detect_format(args.out, args.format)
        tour = load_tour(args.tour) if args.tour else default_tour()
        events = read_trace(path)
    except TraceError as exc:  # read_trace names the file and the line
        print(f"mentorguide export: error: {exc}; a JSONL trace is expected", file=sys.stderr)
        return 2
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    except (ValueError, UnicodeDecodeError) as exc:
        print(f"mentorguide export: error: {exc}; a JSONL trace is expected", file=sys.stderr)
        return 2
    if not events:
        print(f"mentorguide export: error: {path}: the trace is empty", file=sys.stderr)
        return 2
    began = time.perf_counter()
    try:
        out = export_trace(events, args.out, fmt=fmt, tour=tour, start=args.start, media=args.media)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    took = time.perf_counter() - began
    print(f"{fmt} written to {out} ({len(events)} events, {took * 1000:.0f} ms)")
    return 0
