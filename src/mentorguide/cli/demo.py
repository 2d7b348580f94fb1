"""``mentorguide demo``: a short guided tour on the simulated robot, no network, no key.

Three exhibits of the bundled laboratory tour (clean scenarios: no lint errors) are
played one after another on one simulated MENTOR-1, in real time with the live view,
or at once with ``--fast`` (virtual time). It ends with a summary (actions run,
ignored, delayed, interrupted) and writes each exhibit's trace (JSONL) and timeline
(HTML) to a folder it names.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from mentorguide.cli._common import apply_same_instant, fail
from mentorguide.cli.play import Item, add_run_args, play_items, reader_gone
from mentorguide.errors import MentorguideError
from mentorguide.language import parse
from mentorguide.player.player import PlayResult
from mentorguide.player.summary import PlaySummary, summarize
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus

__all__ = ["DEMO_EXHIBITS", "demo_items", "register"]

DEMO_EXHIBITS: tuple[str, ...] = ("mentor1_robot", "soft_gripper", "3d_printer_lab")
"""The bundled exhibits the demo visits, in order (their scenarios lint clean)."""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="a short guided tour on the simulated robot (no network, no key)",
        description=(
            "Play a short tour of the bundled laboratory (three exhibits) on the "
            "simulated MENTOR-1: real time with a live view, or --fast for virtual time. "
            "Ends with a summary and the folder holding the traces. Reference: docs/player.md."
        ),
    )
    add_run_args(parser)
    parser.add_argument(
        "--exhibits",
        default=",".join(DEMO_EXHIBITS),
        help=f"comma-separated exhibit ids of the bundled tour (default: {','.join(DEMO_EXHIBITS)})",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for traces and timelines (default: ./mentorguide-demo, or a temp dir)",
    )
    parser.set_defaults(func=_run)


def demo_items(corpus: Corpus, profile: Profile, exhibit_ids: list[str]) -> list[Item]:
    """The demo's scenarios, parsed; an exhibit with lint errors is refused."""
    items = []
    for n, exhibit_id in enumerate(exhibit_ids, start=1):
        entry = corpus.get(exhibit_id)
        if entry.scenario is None:
            raise MentorguideError(f"demo: exhibit '{exhibit_id}' has no scenario.txt")
        scenario = parse(entry.scenario, profile, corpus.tour)
        if scenario.has_errors:
            raise MentorguideError(
                f"demo: {entry.folder / 'scenario.txt'} has {len(scenario.errors)} lint "
                "error(s); pick clean exhibits with --exhibits (see `mentorguide lint`)"
            )
        title = f"▶ exhibit {n}/{len(exhibit_ids)}: {entry.exhibit.title or exhibit_id}"
        items.append(Item(title=title, scenario=scenario, language=entry.exhibit.language))
    return items


def _out_dir(requested: Path | None) -> Path:
    if requested is not None:
        requested.mkdir(parents=True, exist_ok=True)
        return requested
    here = Path.cwd() / "mentorguide-demo"
    try:
        here.mkdir(parents=True, exist_ok=True)
        probe = here / ".write-test"
        probe.write_text("")
        probe.unlink()
        return here
    except OSError:
        return Path(tempfile.mkdtemp(prefix="mentorguide-demo-"))


def _row(name: str, s: PlaySummary) -> str:
    return (
        f"  {name:<18} {s.duration:7.1f} s {s.tags:5d} {s.started:6d} {s.ignored:8d} "
        f"{s.delayed:8d} {s.interrupted:12d}"
    )


def _run(args: argparse.Namespace) -> int:
    try:
        return _demo(args)
    except BrokenPipeError:
        return reader_gone()


def _demo(args: argparse.Namespace) -> int:
    try:
        profile = apply_same_instant(load_profile("mentor1"), args)
        corpus = load_corpus(bundled_corpus_path())
        ids = [x.strip() for x in args.exhibits.split(",") if x.strip()]
        items = demo_items(corpus, profile, ids)
        out = _out_dir(args.out)
    except (MentorguideError, KeyError, OSError) as exc:
        if isinstance(exc, KeyError):
            print(f"mentorguide demo: error: {exc.args[0]}", file=sys.stderr)
            return 2
        return fail(exc)
    paths = [out / f"{n:02d}_{exhibit_id}.jsonl" for n, exhibit_id in enumerate(ids, start=1)]
    mode = "virtual time" if args.fast else "real time"
    print(
        f"mentorguide demo: a tour of {len(items)} exhibit{'s' if len(items) != 1 else ''} "
        "on the simulated MENTOR-1 "
        f"({mode}, speech: {args.speech}, system: {args.system}, seed {args.seed})"
    )
    try:
        results = play_items(
            items,
            profile=profile,
            tour=corpus.tour,
            args=args,
            trace_path=lambda i, item: paths[i],
        )
    except MentorguideError as exc:
        return fail(exc)
    timelines = _write_timelines(results, ids, paths, profile)
    print()
    print("summary")
    print(
        f"  {'exhibit':<18} {'duration':>9} {'tags':>5} {'actions':>6} {'ignored':>8} {'delayed':>8} {'interrupted':>12}"
    )
    summaries = [summarize(r.trace.events) for r in results]
    for exhibit_id, s in zip(ids, summaries, strict=True):
        print(_row(exhibit_id, s))
    total = PlaySummary(
        duration=sum(s.duration for s in summaries),
        tags=sum(s.tags for s in summaries),
        started=sum(s.started for s in summaries),
        ignored=sum(s.ignored for s in summaries),
        delayed=sum(s.delayed for s in summaries),
        interrupted=sum(s.interrupted for s in summaries),
    )
    print(_row("total", total))
    tags = sum(s.from_tags for s in summaries)
    defaults = sum(s.defaults for s in summaries)
    background = sum(s.background for s in summaries)
    safe = sum(s.safe_moves for s in summaries)
    print(
        f"  actions run: {tags} for tags, {defaults} default behaviour, {background} background, "
        f"{safe} safe-pose moves between exhibits"
    )
    print(f"traces written to {out}/ ({', '.join(p.name for p in paths)})")
    if timelines:
        print(f"timelines: {', '.join(str(p) for p in timelines)} (open in a browser)")
    print("next: mentorguide metrics " + str(paths[0]))
    return 0


def _write_timelines(
    results: list[PlayResult], ids: list[str], paths: list[Path], profile: Profile
) -> list[Path]:
    try:
        from mentorguide.experiment.timeline_html import write_timeline
    except ImportError:
        return []
    written = []
    for result, exhibit_id, path in zip(results, ids, paths, strict=True):
        try:
            written.append(
                write_timeline(
                    result.trace.events,
                    path.with_suffix(".html"),
                    profile,
                    title=f"mentorguide demo: {exhibit_id}",
                )
            )
        except Exception:  # the picture is a bonus; never fail the demo over it
            continue
    return written
