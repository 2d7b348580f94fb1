"""``mentorguide experiment CORPUS_DIR``: the paper's Table 3, baseline vs multi-agent."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
from pathlib import Path
from typing import Any

from mentorguide._secrets import scrub
from mentorguide.cli._common import (
    add_llm_args,
    add_same_instant_arg,
    apply_same_instant,
    fail,
    llm_client,
    llm_url_refusal,
)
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
    add_same_instant_arg(parser)
    parser.add_argument(
        "--ablate",
        choices=("same_instant",),
        default=None,
        help="same_instant: run the multi-agent system both ways (rule 6 and one by one) "
        "in one run; the table shows the rule's effect",
    )
    gen = parser.add_argument_group(
        "scenarios from descriptions (docs/experiment.md): one narrative per exhibit, then "
        "both the multi-agent and the baseline scenario from it, cached in a store"
    )
    gen.add_argument(
        "--generate",
        choices=("offline", "openai"),
        default=None,
        help="make every exhibit's scenarios from its description.txt instead of playing "
        "its scenario.txt / baseline.txt (offline: no network; openai: any compatible LLM)",
    )
    gen.add_argument(
        "--store",
        type=Path,
        default=None,
        metavar="DIR",
        help="scenario store for --generate (default: CORPUS_DIR/generated); a rerun with "
        "the same parameters reads it back and asks nothing",
    )
    add_llm_args(gen)
    gen.add_argument(
        "--max-conflicts",
        type=int,
        default=0,
        metavar="N",
        help="predicted conflicts a generated multi-agent scenario may keep (default 0)",
    )
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from mentorguide.experiment.report import (
        format_ablation,
        format_sources,
        format_table,
        write_report,
    )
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

    refused = llm_url_refusal(args) if args.generate == "openai" else None
    if refused is not None:
        return fail(refused)
    if args.max_conflicts < 0:
        print("mentorguide: error: --max-conflicts must be >= 0", file=sys.stderr)
        return 2
    sequential = None
    try:
        profile = apply_same_instant(load_profile(args.profile), args)
        folder = args.corpus if args.corpus is not None else bundled_corpus_path()
        corpus = load_corpus(folder)
        if not corpus.exhibits:
            print(f"mentorguide: error: corpus {folder}: no exhibit folders", file=sys.stderr)
            return 2
        sources = _sources(args, corpus, profile)
        texts = {key: src.text for key, src in sources.items()}
        origins: dict[str, dict[str, dict[str, Any]]] = {}
        for (exhibit, system), src in sources.items():
            origins.setdefault(exhibit, {})[system] = src.to_json()
        if args.ablate == "same_instant":
            profile = profile.with_control(same_instant="together")
        result = run_experiment(
            corpus,
            profile,
            seeds=args.seeds,
            out=args.out,
            progress=progress,
            scenarios=texts,
            sources=origins,
        )
        if args.ablate == "same_instant":
            sequential = run_experiment(
                corpus,
                profile.with_control(same_instant="sequential"),
                seeds=args.seeds,
                progress=progress,
                scenarios=texts,
                sources=origins,
            )
        report = None
        if args.out is not None:
            report = write_report(result, profile, args.out, corpus_name=corpus.tour.name)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    problems = result.problems() + (sequential.problems() if sequential is not None else [])
    if args.json:
        payload = result.to_json()
        if sequential is not None:
            payload["ablation"] = {"same_instant": {"sequential": sequential.to_json()}}
        print(json.dumps(payload, indent=2, ensure_ascii=False))
    else:
        print(format_table(result))
        if sequential is not None:
            print()
            print(format_ablation(result, sequential))
        print()
        print(format_sources(result))
        print(f"{len(result.runs)} runs in {result.wall_s:.2f} s wall")
        if report is not None:
            print(f"report: {report}")
            print(f"traces: {args.out / 'traces'}; per-scenario CSV: {args.out / 'scenarios.csv'}")
    for p in problems[:20]:
        print(f"invariant problem: {p}", file=sys.stderr)
    return 1 if problems else 0


def _sources(args: argparse.Namespace, corpus: Any, profile: Any) -> Any:
    """The scenarios to play: the corpus files, or generated from the descriptions."""
    from mentorguide.experiment.sources import corpus_scenarios, prepare_scenarios
    from mentorguide.generation import ScenarioStore

    if args.generate is None:
        return corpus_scenarios(corpus)
    store = ScenarioStore(args.store if args.store is not None else corpus.folder / "generated")

    def say(line: str) -> None:
        if not args.quiet:
            print(f"· {scrub(line)}", file=sys.stderr, flush=True)

    async def make() -> Any:
        if args.generate == "offline":
            return await prepare_scenarios(
                corpus, profile, store, max_conflicts=args.max_conflicts, progress=say
            )
        async with llm_client(args) as client:
            return await prepare_scenarios(
                corpus, profile, store, client=client, max_conflicts=args.max_conflicts,
                progress=say,
            )  # fmt: skip

    return asyncio.run(make())
