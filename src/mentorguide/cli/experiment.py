"""``mentorguide experiment CORPUS_DIR``: the paper's Table 3, baseline vs multi-agent."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mentorguide.cli._common import fail
from mentorguide.errors import MentorguideError

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "experiment",
        help="run the paper's experiment: every exhibit on the baseline and the multi-agent system",
        description=(
            "Play every exhibit's scenario.txt on the multi-agent system and its "
            "baseline.txt on the baseline system, in virtual time on the simulated robot, "
            "for several seeds; print the paper's Table 3 (metric, baseline, multi-agent, "
            "relative change %) and, with --out, write every trace, CSVs and an HTML report."
        ),
    )
    parser.add_argument(
        "corpus",
        nargs="?",
        type=Path,
        default=None,
        metavar="CORPUS_DIR",
        help="corpus folder (tour.toml + one folder per exhibit); default: the bundled corpus",
    )
    parser.add_argument(
        "--seeds", type=int, default=5, metavar="N", help="seeds 0..N-1 per scenario (default 5)"
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="write traces/, runs.csv, scenarios.csv, table.txt and report.html here",
    )
    parser.add_argument(
        "--profile",
        default="mentor1",
        help="robot profile: a bundled name or a TOML file (default: mentor1)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from mentorguide.experiment.report import format_table, write_report
    from mentorguide.experiment.runner import RunResult, run_experiment
    from mentorguide.profile import load_profile
    from mentorguide.tour import bundled_corpus_path, load_corpus

    if args.seeds < 1:
        print(f"mentorguide: error: --seeds must be at least 1 (got {args.seeds})", file=sys.stderr)
        return 2
    tty = sys.stderr.isatty()

    def progress(done: int, total: int, run: RunResult) -> None:
        if args.quiet:
            return
        line = (
            f"[{done:>3}/{total}] {run.exhibit} {run.system} seed {run.seed}: "
            f"{run.metrics.duration_s:.1f} s scenario, {run.metrics.total_actions} actions, "
            f"{run.metrics.interrupted} interrupted"
        )
        if run.problems:
            line += f", {len(run.problems)} INVARIANT PROBLEM(S)"
        if tty:
            end = "\n" if done == total else ""
            print(f"\r\x1b[2K{line}", end=end, file=sys.stderr, flush=True)
        else:
            print(line, file=sys.stderr)

    try:
        profile = load_profile(args.profile)
        folder = args.corpus if args.corpus is not None else bundled_corpus_path()
        corpus = load_corpus(folder)
        if not corpus.exhibits:
            print(f"mentorguide: error: corpus {folder}: no exhibit folders", file=sys.stderr)
            return 2
        result = run_experiment(corpus, profile, seeds=args.seeds, out=args.out, progress=progress)
        report = None
        if args.out is not None:
            report = write_report(result, profile, args.out, corpus_name=corpus.tour.name)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    problems = result.problems()
    if args.json:
        print(json.dumps(result.to_json(), indent=2, ensure_ascii=False))
    else:
        print(format_table(result))
        print(f"{len(result.runs)} runs in {result.wall_s:.2f} s wall")
        if report is not None:
            print(f"report: {report}")
            print(f"traces: {args.out / 'traces'}; per-scenario CSV: {args.out / 'scenarios.csv'}")
    for p in problems[:20]:
        print(f"invariant problem: {p}", file=sys.stderr)
    return 1 if problems else 0
