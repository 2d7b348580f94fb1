"""``mentorguide tour [TOUR_OR_CORPUS]``: a whole guided tour, the project's main job.

The behaviour tree of SPEC §10 runs the intro, then for each exhibit: safe state,
navigation to its stand (one retry), the exhibit's scenario on the forest, and on failure
a short apology; then the outro. Operator commands (SPEC §11) come from the live view's
keys, ``--operator "T COMMAND"`` and the Zenoh key ``mentorguide/<robot>/operator``;
``--fault`` injects navigation failures and robot losses. It ends with a summary per
exhibit; exit 0 when the tour completed (skips are listed, not errors), 3 for
``robot_lost``, 2 for bad input, 4 when another controller owns the robot, 143 after
SIGTERM (handled like Ctrl-C: the tour trace is written). Reference: docs/tour.md.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mentorguide.cli._common import (
    EXIT_ROBOT_LOST,
    Terminated,
    add_backend_args,
    add_same_instant_arg,
    add_zenoh_security_args,
    apply_same_instant,
    fail,
    fail_robot,
    fail_terminated,
    robot_backend_options,
    seconds,
    until_terminated,
)
from mentorguide.cli._live import add_foxglove_arg, open_foxglove
from mentorguide.cli.play import add_people_arg, check_fast_backend, open_people, reader_gone
from mentorguide.clock import LoopClock, RealClock, VirtualClock
from mentorguide.errors import (
    BackendUnavailable,
    MentorguideError,
    ProfileError,
    RobotBusy,
    RobotLost,
)
from mentorguide.guide import ScenarioChooser, TourFaults, TourResult, TourRunner, parse_fault
from mentorguide.guide.present import LLM_CHOICES
from mentorguide.operator import OperatorCommand, parse_script_entry
from mentorguide.player.live import LiveView
from mentorguide.player.session import SYSTEMS
from mentorguide.player.speech import SPEECH_ENGINES, open_speech
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus
from mentorguide.trace import Trace, write_trace

__all__ = [
    "EXIT_ROBOT_LOST",
    "add_tour_args",
    "load_tour_corpus",
    "print_summary",
    "register",
    "run_tour",
]


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "tour",
        help="run a whole guided tour (behaviour tree, navigation, operator control)",
        description=(
            "Run a tour: intro, each exhibit (safe state, navigation to its stand, its "
            "scenario on the forest; an apology when it fails), outro. Real time with a "
            "live view (keys p r s R g q), or --fast for virtual time. Reference: docs/tour.md."
        ),
    )
    parser.add_argument(
        "source",
        nargs="?",
        default=None,
        metavar="TOUR_OR_CORPUS",
        help="a corpus folder or its tour.toml (default: the bundled laboratory tour)",
    )
    add_tour_args(parser)
    parser.add_argument(
        "--exhibits", default=None, help="comma-separated exhibit ids, in visiting order"
    )
    parser.set_defaults(func=_run)


def add_tour_args(parser: argparse.ArgumentParser) -> None:
    """Flags shared by ``tour`` and ``demo``."""
    parser.add_argument("--fast", action="store_true", help="virtual time: run at once")
    parser.add_argument("--profile", default="mentor1", help="robot profile (default mentor1)")
    add_backend_args(parser, "mentor_1 on Zenoh, the root namespace on ROS")
    parser.add_argument(
        "--speech", choices=(*SPEECH_ENGINES, "robot"), default="model", help="speech engine"
    )
    parser.add_argument("--system", choices=tuple(SYSTEMS), default="multiagent")
    parser.add_argument("--seed", type=int, default=0, help="seed for every random choice")
    parser.add_argument("--lead", type=seconds, default=0.0, help="send long actions early (s)")
    parser.add_argument(
        "--llm",
        choices=LLM_CHOICES,
        default="none",
        help="scenarios: none = stored, else scenario.txt (default); offline or openai generate",
    )
    parser.add_argument("--model", default=None, help="LLM model (with --llm openai)")
    parser.add_argument(
        "--base-url",
        default=os.environ.get("OPENAI_BASE_URL", "https://api.openai.com/v1"),
        help="OpenAI-compatible API root (with --llm openai)",
    )
    parser.add_argument("--api-key-env", default="OPENAI_API_KEY")
    parser.add_argument(
        "--gen-timeout",
        type=seconds,
        default=20.0,
        help="seconds generation may take per exhibit before the fallback (default 20)",
    )
    parser.add_argument("--store", type=Path, default=None, help="scenario store folder")
    parser.add_argument(
        "--operator",
        action="append",
        default=[],
        metavar="'T COMMAND'",
        help="an operator command at tour time T (s), e.g. '12 pause' (repeatable)",
    )
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="FAULT",
        help="nav:ID, nav-once:ID or robot-lost:T:S (repeatable; simulated robot)",
    )
    parser.add_argument(
        "--recover-timeout",
        type=seconds,
        default=None,
        help="seconds to wait for a lost robot (default: the tour's, 30)",
    )
    parser.add_argument("--trace", type=Path, default=None, help="write the tour trace (JSONL)")
    parser.add_argument(
        "--timeline", type=Path, default=None, metavar="DIR", help="write timeline pictures here"
    )
    parser.add_argument("--show-tree", action="store_true", help="print the behaviour tree first")
    parser.add_argument("--quiet", action="store_true", help="no live view, only the summary")
    add_people_arg(parser)
    parser.add_argument(
        "--answer-timeout",
        type=seconds,
        default=4.0,
        help="seconds an answer to a question may take from the LLM (--llm openai) "
        "before the offline answer (default 4)",
    )
    add_same_instant_arg(parser)
    add_foxglove_arg(parser)
    add_zenoh_security_args(parser)
    from mentorguide.cli.play import _scale
    from mentorguide.cli.replay import add_console_args

    parser.add_argument(
        "--time-scale",
        type=_scale,
        default=None,
        metavar="X",
        help="run X times faster than real time (simulated robot, timing model; e.g. 4)",
    )
    add_console_args(parser, default=None)


def load_tour_corpus(source: str | None) -> Corpus:
    """A corpus folder, or the tour.toml inside one; the bundled corpus by default."""
    if source is None:
        return load_corpus(bundled_corpus_path())
    path = Path(source)
    if path.is_file() and path.suffix == ".toml":
        return load_corpus(path.parent)
    if path.is_dir():
        return load_corpus(path)
    raise ProfileError(
        f"{path}: no such corpus folder or tour file; give a folder with tour.toml (and one "
        f"folder per exhibit), or omit it for the bundled tour ({bundled_corpus_path()})"
    )


def _run(args: argparse.Namespace) -> int:
    try:
        corpus = load_tour_corpus(args.source)
        ids = (
            [x.strip() for x in args.exhibits.split(",") if x.strip()]
            if args.exhibits
            else list(corpus.tour.exhibit_ids)
        )
        return run_tour(args, corpus, ids, title="mentorguide tour")
    except BrokenPipeError:
        return reader_gone()
    except Terminated as cut:
        return fail_terminated("tour", args.trace, cut)
    except (RobotLost, RobotBusy) as exc:
        return fail_robot("tour", exc, args.trace)
    except (MentorguideError, OSError) as exc:
        return fail(exc)


def run_tour(
    args: argparse.Namespace,
    corpus: Corpus,
    ids: Sequence[str],
    *,
    title: str,
    out: Callable[[str], None] = print,
) -> int:
    """Check the inputs, run the tour, print the summary; the exit code."""
    profile = apply_same_instant(load_profile(args.profile), args)
    script = [parse_script_entry(entry) for entry in args.operator]
    faults = parse_fault(args.fault)
    check_fast_backend(args)
    if (faults.nav or faults.losses) and args.backend != "sim":
        raise BackendUnavailable(
            f"--fault works on the simulated robot; give it to `mentorguide sim-robot` "
            f"instead of --backend {args.backend}, or drop it"
        )
    for flag, path in (("--trace", args.trace),):
        if path is not None and Path(path).is_dir():
            raise ProfileError(f"{flag} {path}: is a folder; give a file name")
    if not ids:
        raise ProfileError(
            f"--exhibits {args.exhibits!r} names no exhibit; give ids separated by commas, "
            f"e.g. --exhibits {','.join(corpus.tour.exhibit_ids[:2]) or 'ID1,ID2'}"
            if args.exhibits
            else f"{corpus.folder}: the tour has no exhibits; add [[exhibit]] tables to its tour.toml"
        )
    for exhibit_id in ids:
        entry = next((e for e in corpus.exhibits if e.id == exhibit_id), None)
        if corpus.tour.exhibit(exhibit_id) is None or entry is None:
            raise ProfileError(
                f"{corpus.folder}: no exhibit '{exhibit_id}' (with a folder); it has "
                f"{', '.join(e.id for e in corpus.exhibits)}"
            )
    chooser = _chooser(args, corpus, profile)
    if args.show_tree:
        out(_tree_text(corpus, profile, ids))
    mode = "virtual time" if args.fast else "real time"
    if getattr(args, "time_scale", None):
        mode = f"{args.time_scale:g}× real time"
    out(
        f"{title}: {corpus.tour.name}, {len(ids)} exhibit{'s' if len(ids) != 1 else ''} "
        f"on {args.backend} ({mode}, speech {args.speech}, scenarios {args.llm}, seed {args.seed})"
    )
    if args.llm == "openai" and args.fast:
        # generate first, in real time: a virtual clock would jump past the LLM's timeout
        RealClock().run(_with_client(args, chooser, lambda c: c.prefetch(list(ids))))
    from mentorguide.cli.play import _check_clock_args
    from mentorguide.clock import ScaledClock

    _check_clock_args(args)
    clock: VirtualClock | RealClock | ScaledClock
    if getattr(args, "time_scale", None):
        clock = ScaledClock(args.time_scale)
    else:
        clock = VirtualClock() if args.fast else RealClock()
    # SIGTERM is handled like Ctrl-C (SPEC §12): preempt, safe state, the trace written
    ended: dict[str, bool] = {}  # how the run left the robot's limbs (for the last line)
    try:
        result = clock.run(
            until_terminated(
                _with_client(
                    args,
                    chooser,
                    lambda c: _tour(args, corpus, profile, ids, c, faults, script, ended),
                )
            )
        )
    except KeyboardInterrupt:
        cut = Terminated("interrupted by Ctrl-C", ctrl_c=True)
        cut.safe = ended.get("safe")
        raise cut from None
    except Terminated as exc:
        exc.safe = ended.get("safe")
        raise
    print_summary(result, out)
    if args.trace is not None:
        out(f"tour trace written to {args.trace}")
    if args.timeline is not None:
        from mentorguide.guide.report import write_tour_timelines

        written = write_tour_timelines(result.trace.events, args.timeline, profile, title=title)
        out(f"timelines written to {args.timeline}/ ({len(written)} files; open index.html)")
    return 0 if result.ok else EXIT_ROBOT_LOST


def _chooser(args: argparse.Namespace, corpus: Corpus, profile: Profile) -> ScenarioChooser:
    from mentorguide.generation.store import ScenarioStore

    store = ScenarioStore(args.store) if args.store is not None else None
    return ScenarioChooser(
        corpus,
        profile,
        llm="none" if args.llm == "openai" else args.llm,  # the client is set when opened
        store=store,
        timeout=args.gen_timeout,
    )


async def _with_client(
    args: argparse.Namespace, chooser: ScenarioChooser, body: Callable[[ScenarioChooser], Any]
) -> Any:
    """Open the LLM client (``--llm openai``) around ``body``."""
    if args.llm != "openai" or chooser.client is not None:
        return await body(chooser)
    from mentorguide.generation.llm import DEFAULT_MODEL, OpenAIChatClient

    async with OpenAIChatClient(
        args.base_url,
        args.model or DEFAULT_MODEL,
        api_key_env=args.api_key_env,
        timeout=args.gen_timeout,
        max_retries=1,
    ) as client:
        chooser.client, chooser.llm = client, "openai"
        try:
            return await body(chooser)
        finally:
            chooser.client = None


def _tree_text(corpus: Corpus, profile: Profile, ids: Sequence[str]) -> str:
    from mentorguide.backends.sim import SimRobot
    from mentorguide.player.speech import TimingModel

    clock = LoopClock()
    runner = TourRunner(
        corpus,
        profile,
        SimRobot(profile),
        clock=clock,
        trace=Trace(),
        speech=TimingModel(clock),
        exhibits=ids,
    )
    return runner.show_tree()


def _header(args: argparse.Namespace, profile: Profile, corpus: Corpus) -> dict[str, Any]:
    """The tour trace's header fields (:func:`mentorguide.trace.make_header`)."""
    from mentorguide.trace import make_header

    record = make_header(
        profile=profile.name,
        system=args.system,
        seed=args.seed,
        clock="virtual" if args.fast else "real",
        tour=corpus.tour.name,
        backend=args.backend,
    )
    return {k: v for k, v in record.items() if k != "event"}


def _backend_options(
    args: argparse.Namespace, corpus: Corpus, faults: TourFaults
) -> dict[str, Any]:
    options = robot_backend_options(args, "tour", zenoh_robot="mentor_1")
    tour = corpus.tour
    if args.backend == "sim":
        options.update(
            nav_faults=faults.nav_faults(tour),
            base=(tour.start_pose.x, tour.start_pose.y, tour.start_pose.heading),
            base_speed=tour.base_speed,
            base_turn_rate=tour.base_turn_rate,
        )
    return options


async def _tour(
    args: argparse.Namespace,
    corpus: Corpus,
    profile: Profile,
    ids: Sequence[str],
    chooser: ScenarioChooser,
    faults: TourFaults,
    script: list[OperatorCommand],
    ended: dict[str, bool] | None = None,
) -> TourResult:
    from mentorguide.backends import backend_speech, open_backend, publish_trace
    from mentorguide.guide.keys import KeyReader, subscribe_operator

    clock = LoopClock()
    live = not args.fast and not args.quiet
    local = None
    if args.speech != "robot":
        local = open_speech(
            args.speech, clock, words=live, notice=lambda m: print(m, file=sys.stderr)
        )
        check = getattr(local, "check_output", None)
        if callable(check):
            check()
    async with (
        open_backend(args.backend, profile, **_backend_options(args, corpus, faults)) as actuator,
        open_people(args, profile) as people,
    ):
        speech = local or backend_speech(actuator, clock)
        if speech is None:
            raise BackendUnavailable(
                f"backend '{args.backend}' has no speech service of its own; use --speech model"
            )
        trace = Trace(clock.now)
        publish_trace(actuator, trace)
        view = LiveView(profile, title="") if live else None
        runner = TourRunner(
            corpus,
            profile,
            actuator,
            clock=clock,
            trace=trace,
            speech=speech,
            system=args.system,
            seed=args.seed,
            exhibits=ids,
            chooser=chooser,
            on_speech=view.on_speech if view is not None else None,
            lead=args.lead,
            words=live,
            recover_timeout=args.recover_timeout,
            backend=args.backend,
            header=_header(args, profile, corpus),
            script=script,
            losses=faults.losses,
            people=people,
            answer_timeout=args.answer_timeout,
        )
        console = _open_console(args, corpus, profile, trace, runner, clock)
        if view is not None:
            view.status = runner.status_line
            view.keys_help = KeyReader.HELP
            trace.add_sink(view.on_trace)
        elif not args.quiet:
            trace.add_sink(_plain_progress)
        async with contextlib.AsyncExitStack() as stack:
            foxglove = await stack.enter_async_context(
                open_foxglove(getattr(args, "foxglove", None), profile, corpus.tour)
            )
            if foxglove is not None:
                foxglove.attach(trace)  # --foxglove: live, the same channels as an export
            if view is not None:
                await stack.enter_async_context(view)
                keys = KeyReader(runner.channel, view=view)
                stack.enter_context(keys)
            unsubscribe = subscribe_operator(actuator, runner.channel)
            if unsubscribe is not None:
                stack.callback(unsubscribe)
            if getattr(actuator, "session", None) is not None:  # a fleet's late console
                from mentorguide.console.fleet import serve_history, trace_history

                stack.callback(serve_history(actuator, lambda: trace_history(trace.events)))
            if console is not None:
                stack.push_async_callback(asyncio.to_thread, console.stop)
            try:
                result = await runner.run()
            finally:
                if ended is not None:  # False: a lost robot's limbs could not be sent safe
                    ended["safe"] = runner.body_safe
                if args.trace is not None:
                    write_trace(trace.events, args.trace)
        return result


def _open_console(
    args: argparse.Namespace,
    corpus: Corpus,
    profile: Profile,
    trace: Trace,
    runner: TourRunner,
    clock: LoopClock,
) -> Any:
    """``--console [HOST:]PORT``: the web console, commands into the tour's channel."""
    if not getattr(args, "console", None):
        return None
    from mentorguide.backends.conversions.zenoh import robot_id
    from mentorguide.console.live import tour_handler
    from mentorguide.console.server import Console, RobotFeed, parse_address
    from mentorguide.console.state import Room

    host, port = parse_address(args.console)
    console = Console(token=args.token, title=f"mentorguide: {corpus.tour.name}")
    feed = console.add_feed(
        RobotFeed(
            robot=args.robot or robot_id(profile.name),
            room=Room.from_tour(corpus.tour),
            now=clock.peek,
            handler=tour_handler(runner.channel),
            loop=asyncio.get_running_loop(),
            title=corpus.tour.name,
        )
    )
    feed.header = {"event": "header", **_header(args, profile, corpus)}
    trace.add_sink(feed.publish)
    console.start(
        host, port, allow_remote=args.allow_remote, warn=lambda m: print(m, file=sys.stderr)
    )
    print(f"console: {console.url_with_token()}", flush=True)
    return console


def _plain_progress(event: dict[str, Any]) -> None:
    """Tour events as lines (``--fast`` without ``--quiet``)."""
    kind = event.get("event")
    t = float(event.get("t", 0.0))
    if kind == "exhibit_start":
        print(f"[{t:7.1f} s] ▶ {event.get('exhibit')}: {event.get('title', '')}")
    elif kind == "nav_done":
        print(
            f"[{t:7.1f} s]   arrived at {event.get('pose')} after {event.get('duration', 0):.1f} s"
        )
    elif kind == "nav_fail":
        print(
            f"[{t:7.1f} s]   navigation failed (attempt {event.get('attempt')}): {event.get('reason')}"
        )
    elif kind == "exhibit_done":
        reason = f" ({event['reason']})" if event.get("reason") else ""
        print(f"[{t:7.1f} s]   {event.get('exhibit')}: {event.get('outcome')}{reason}")
    elif kind == "operator":
        print(
            f"[{t:7.1f} s]   operator ({event.get('source')}): {event.get('command')} → {event.get('result')}"
        )


def print_summary(result: TourResult, out: Callable[[str], None] = print) -> None:
    """Per exhibit: outcome, duration, tags, actions, ignored, delayed; the tour total."""
    out("")
    out(f"summary: tour {result.reason}, {result.duration:.1f} s")
    out(
        f"  {'exhibit':<22} {'outcome':<10} {'duration':>9} {'nav':>6} {'tags':>5} "
        f"{'actions':>7} {'ignored':>7} {'delayed':>7}"
    )
    totals = [0.0, 0.0, 0, 0, 0, 0]
    for rec in result.records:
        s = rec.summary
        out(
            f"  {rec.exhibit:<22} {rec.outcome:<10} {rec.duration:7.1f} s {rec.nav_seconds:5.1f}s "
            f"{s.tags:5d} {s.started:7d} {s.ignored:7d} {s.delayed:7d}"
            + (f"  ({rec.reason})" if rec.reason else "")
        )
        totals[0] += rec.duration
        totals[1] += rec.nav_seconds
        totals[2] += s.tags
        totals[3] += s.started
        totals[4] += s.ignored
        totals[5] += s.delayed
    out(
        f"  {'total':<22} {'':<10} {totals[0]:7.1f} s {totals[1]:5.1f}s {int(totals[2]):5d} "
        f"{int(totals[3]):7d} {int(totals[4]):7d} {int(totals[5]):7d}"
    )
    presented = sum(1 for r in result.records if r.outcome == "presented")
    skipped = [r.exhibit for r in result.records if r.outcome == "skipped"]
    out(
        f"  presented {presented}, skipped {len(skipped)}"
        + (f" ({', '.join(skipped)})" if skipped else "")
        + f", failed {sum(1 for r in result.records if r.outcome == 'failed')}"
    )
