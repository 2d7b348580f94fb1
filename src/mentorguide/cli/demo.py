"""``mentorguide demo``: a short guided tour on the simulated robot, no network, no key.

The project's main job in one command: a real tour of the bundled laboratory (intro,
three exhibits, outro) run by the behaviour tree of SPEC §10 — safe state, navigation
to each stand, the exhibit's scenario on the forest — on one simulated MENTOR-1, in real
time with the live view (operator keys p r s R g q), or at once with ``--fast``
(virtual time). It ends with the tour's summary and writes the tour trace (JSONL) and its
timeline pictures (HTML) to a folder it names. Everything ``mentorguide tour`` takes
works here too (``--operator``, ``--fault``, ``--llm``...).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from mentorguide.cli._common import Terminated, fail, fail_robot, fail_terminated
from mentorguide.cli.play import reader_gone
from mentorguide.cli.tour import add_tour_args, run_tour
from mentorguide.errors import MentorguideError, RobotBusy, RobotLost
from mentorguide.tour import bundled_corpus_path, load_corpus

__all__ = ["DEMO_EXHIBITS", "register"]

DEMO_EXHIBITS: tuple[str, ...] = ("mentor1_robot", "soft_gripper", "3d_printer_lab")
"""The bundled exhibits the demo visits, in order (their scenarios lint clean)."""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="a short guided tour on the simulated robot (no network, no key)",
        description=(
            "A short tour of the bundled laboratory (intro, three exhibits, outro) on the "
            "simulated MENTOR-1: real time with a live view and operator keys, or --fast "
            "for virtual time. Ends with a summary and the folder holding the tour trace "
            "and timelines. Reference: docs/tour.md."
        ),
    )
    add_tour_args(parser)
    parser.add_argument(
        "--exhibits",
        default=",".join(DEMO_EXHIBITS),
        help=f"comma-separated exhibit ids of the bundled tour (default: {','.join(DEMO_EXHIBITS)})",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for the trace and timelines (default: ./mentorguide-demo, or a temp dir)",
    )
    parser.set_defaults(func=_run)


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


def _run(args: argparse.Namespace) -> int:
    try:
        corpus = load_corpus(bundled_corpus_path())
        ids = [x.strip() for x in args.exhibits.split(",") if x.strip()]
        out = _out_dir(args.out)
        if args.trace is None:
            args.trace = out / "tour.jsonl"
        if args.timeline is None:
            args.timeline = out / "timeline"
        code = run_tour(args, corpus, ids, title="mentorguide demo")
        print(f"next: mentorguide metrics {args.trace}")
        return code
    except BrokenPipeError:
        return reader_gone()
    except Terminated as cut:  # the tour trace holds what was played
        return fail_terminated("demo", args.trace, cut)
    except (RobotLost, RobotBusy) as exc:
        return fail_robot("demo", exc, args.trace)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
