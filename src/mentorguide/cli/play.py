"""``mentorguide play FILE``: play a scenario on a robot, in sync with speech.

The file is linted first (against the profile and the tour) and refused when it has
errors, unless ``--repair`` (then the repaired scenario plays, bad tags dropped, and the
changes are listed). In real time a live view shows the sentence being spoken and what
each body part does; ``--fast`` runs in virtual time instead. A summary closes the run
and ``--trace OUT.jsonl`` keeps every decision.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import sys
from collections.abc import AsyncIterator, Awaitable, Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mentorguide.audience import load_people
from mentorguide.cli._common import (
    Terminated,
    add_backend_args,
    add_limit_args,
    add_profile_args,
    add_same_instant_arg,
    add_zenoh_security_args,
    apply_same_instant,
    fail,
    fail_robot,
    fail_terminated,
    load_profile_and_tour,
    read_scenario,
    robot_backend_options,
    seconds,
    until_terminated,
    zenoh_security_options,
)
from mentorguide.cli._live import add_foxglove_arg, open_foxglove
from mentorguide.clock import LoopClock, RealClock, ScaledClock, VirtualClock
from mentorguide.errors import BackendUnavailable, MentorguideError, RobotBusy, RobotLost
from mentorguide.language import Scenario, parse
from mentorguide.operator import OperatorCommand, parse_script_entry
from mentorguide.player.live import LiveView
from mentorguide.player.player import Player, PlayResult
from mentorguide.player.session import (
    SYSTEMS,
    available_systems,
    detect_language,
    play_on,
)
from mentorguide.player.speech import SPEECH_ENGINES, open_speech
from mentorguide.player.summary import summarize
from mentorguide.profile import Profile
from mentorguide.protocols import ChatClient, PeopleSource
from mentorguide.questions import AnswerContext
from mentorguide.questions.flow import QuestionFlow, apply_commands
from mentorguide.tour import Tour
from mentorguide.trace import Trace

__all__ = [
    "Item",
    "add_people_arg",
    "add_question_args",
    "add_run_args",
    "check_fast_backend",
    "describe_changes",
    "open_answer_llm",
    "open_people",
    "operator_commands",
    "play_items",
    "reader_gone",
    "register",
]


def _scale(text: str) -> float:
    """An argparse type: a time scale, a number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0 (got {text!r})") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number > 0 (got {text})")
    return value


def add_run_args(parser: argparse.ArgumentParser) -> None:
    """Flags shared by ``play`` and ``demo``: clock, speech, system, seed, backend."""
    parser.add_argument(
        "--fast", action="store_true", help="virtual time: run at once, no live view"
    )
    parser.add_argument(
        "--time-scale",
        type=_scale,
        default=None,
        metavar="X",
        help="run X times faster than real time (simulated robot and timing model only; "
        "e.g. 4 to watch at 4×)",
    )
    parser.add_argument(
        "--speech",
        choices=(*SPEECH_ENGINES, "robot"),
        default="model",
        help="speech engine: the timing model (silent), espeak-ng, or the robot's own "
        "speech service over --backend zenoh/ros (default: model)",
    )
    parser.add_argument(
        "--system",
        choices=tuple(SYSTEMS),
        default="multiagent",
        help="controlling system: the multi-agent forest or the paper's baseline",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed for every random choice")
    parser.add_argument(
        "--lead",
        type=seconds,
        default=0.0,
        help="send long actions (anim, exh) this many seconds before their word",
    )
    add_backend_args(parser, "from the profile on Zenoh, the root namespace on ROS")
    add_zenoh_security_args(parser)
    parser.add_argument("--wav", type=Path, default=None, help="write espeak-ng audio to FILE")
    parser.add_argument("--quiet", action="store_true", help="no live view, only the summary")
    from mentorguide.cli.replay import add_console_args

    add_console_args(parser, default=None)
    add_same_instant_arg(parser)
    add_foxglove_arg(parser)


def add_people_arg(parser: argparse.ArgumentParser) -> None:
    """``--people FILE.toml|zenoh|ros``: the live audience (SPEC §11, docs/interaction.md)."""
    parser.add_argument(
        "--people",
        default=None,
        metavar="FILE.toml|zenoh|ros",
        help="live audience for eye contact: a scripted people file, 'zenoh' for the "
        "robot's people key (mentorguide/<robot_id>/people at --zenoh-endpoint), or 'ros' "
        "for ROS4HRI topics (/humans/faces/tracked, face_<id> frames in map)",
    )


def add_question_args(parser: argparse.ArgumentParser) -> None:
    """``--operator "T CMD"`` (repeatable) and the LLM that answers questions."""
    parser.add_argument(
        "--operator",
        action="append",
        default=[],
        metavar='"T COMMAND"',
        help="operator command at scenario time T seconds (repeatable): pause, resume, "
        "stop, or question [PERSON] TEXT, e.g. --operator '4 question 2 How heavy is it?'",
    )
    parser.add_argument(
        "--llm-url",
        default=None,
        metavar="URL",
        help="OpenAI-compatible endpoint for answers to questions (default: offline answers)",
    )
    parser.add_argument("--llm-model", default="gpt-4o", help="model name for --llm-url")
    parser.add_argument(
        "--api-key-env", default="OPENAI_API_KEY", help="environment variable with the key"
    )
    parser.add_argument(
        "--answer-timeout",
        type=seconds,
        default=4.0,
        help="seconds an answer may take from the LLM before the offline answer (4)",
    )


def operator_commands(args: argparse.Namespace) -> list[OperatorCommand]:
    """The ``--operator`` entries, parsed (an error names the bad entry)."""
    return [parse_script_entry(entry) for entry in getattr(args, "operator", None) or ()]


@contextlib.asynccontextmanager
async def open_answer_llm(args: argparse.Namespace) -> AsyncIterator[ChatClient | None]:
    """The LLM client ``--llm-url`` names (none: offline answers), closed afterwards."""
    url = getattr(args, "llm_url", None)
    if not url:
        yield None
        return
    from mentorguide.generation.llm import OpenAIChatClient

    timeout = float(getattr(args, "answer_timeout", 4.0))
    async with OpenAIChatClient(
        url,
        args.llm_model,
        api_key_env=args.api_key_env,
        timeout=max(timeout, 0.1),
        max_retries=0,
    ) as client:
        yield client


@contextlib.asynccontextmanager
async def open_people(
    args: argparse.Namespace, profile: Profile
) -> AsyncIterator[PeopleSource | None]:
    """The people source ``--people`` names (none without the flag), closed afterwards."""
    spec = getattr(args, "people", None)
    if spec is None:
        yield None
        return
    if spec == "zenoh":
        from mentorguide.audience.zenoh import ZenohPeople
        from mentorguide.backends.conversions.zenoh import robot_id
        from mentorguide.backends.zenoh import DEFAULT_ENDPOINT

        endpoint = getattr(args, "zenoh_endpoint", None) or DEFAULT_ENDPOINT
        people = ZenohPeople.open(
            endpoint, robot=robot_id(profile.name), **zenoh_security_options(args)
        )
        async with await people as source:
            yield source
        return
    if spec == "ros":
        from mentorguide.audience.ros import RosPeople

        ros_source = await asyncio.to_thread(RosPeople.open)
        try:
            yield ros_source
        finally:
            ros_source.close()
        return
    yield load_people(spec)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "play",
        help="play a scenario on the robot in sync with speech",
        description=(
            "Lint a scenario file, then play it: each tag goes to the controller when "
            "its word is spoken. Real time with a live view by default; --fast for "
            "virtual time. Reference: docs/player.md."
        ),
    )
    parser.add_argument("file", metavar="FILE", help="scenario text file ('-' for stdin)")
    add_profile_args(parser)
    add_limit_args(parser)
    add_run_args(parser)
    parser.add_argument("--trace", type=Path, default=None, help="write the trace (JSONL) here")
    parser.add_argument(
        "--timeline",
        type=Path,
        default=None,
        metavar="OUT.html",
        help="write the timeline picture (self-contained HTML/SVG) here",
    )
    parser.add_argument(
        "--repair",
        action="store_true",
        help="play a file with errors: drop the bad tags (and say what changed)",
    )
    parser.add_argument("--language", default=None, help="speech language (default: detected)")
    add_people_arg(parser)
    add_question_args(parser)
    parser.add_argument(
        "--description",
        type=Path,
        default=None,
        metavar="FILE",
        help="what questions are answered from (default: the scenario's own text)",
    )
    parser.set_defaults(func=_run)


@dataclass(frozen=True)
class Item:
    """One scenario to play, with a title for the live view."""

    title: str
    scenario: Scenario
    language: str | None = None
    description: str | None = None
    """What questions are answered from (default: the scenario's text)."""
    exhibit_id: str | None = None


def describe_changes(scenario: Scenario) -> list[str]:
    """What lint repaired (warnings) and dropped (errors), one line each."""
    out = []
    for d in scenario.diagnostics:
        if d.severity == "info":
            continue
        verb = "dropped " if d.severity == "error" else "repaired"
        fix = f" → {d.fix}" if d.fix else ""
        out.append(f"  {verb} line {d.line}:{d.col}  {d.message}{fix}")
    return out


def _say(text: str) -> None:
    print(text, file=sys.stderr)


def check_fast_backend(args: argparse.Namespace) -> None:
    """``--fast`` with a remote robot is refused (``play`` and ``tour``): a virtual clock
    jumps past every deadline while a real robot moves in real time."""
    if args.fast and args.backend != "sim":
        raise BackendUnavailable(
            f"--fast (virtual time) works only with --backend sim; the {args.backend} robot "
            "moves in real time, so drop --fast (--quiet still hides the live view)"
        )


def _check_clock_args(args: argparse.Namespace) -> None:
    scale = getattr(args, "time_scale", None)
    if scale is None:
        return
    if args.fast:
        raise BackendUnavailable(
            "--time-scale and --fast: pick one (--fast is virtual time, as fast as possible)"
        )
    if args.backend != "sim" or args.speech not in ("model",):
        raise BackendUnavailable(
            f"--time-scale works with --backend sim and --speech model only (got --backend "
            f"{args.backend}, --speech {args.speech}): a real robot and real audio keep real time"
        )


def play_items(
    items: Sequence[Item],
    *,
    profile: Profile,
    tour: Tour,
    args: argparse.Namespace,
    trace_path: Callable[[int, Item], Path | None],
    out: Callable[[str], None] = print,
) -> list[PlayResult]:
    """Play scenarios one after another on one robot (real or virtual time).

    Raises :class:`~mentorguide.cli._common.Terminated` after SIGTERM (every trace
    played so far written), :class:`~mentorguide.errors.RobotLost` when the robot went
    away mid-run (its trace ends ``done`` reason ``robot_lost``)."""
    check_fast_backend(args)
    _check_clock_args(args)
    clock: VirtualClock | RealClock | ScaledClock
    if getattr(args, "time_scale", None):
        clock = ScaledClock(args.time_scale)
    else:
        clock = VirtualClock() if args.fast else RealClock()
    # SIGTERM is handled like Ctrl-C (SPEC §12): preempt, safe state, traces written
    return clock.run(until_terminated(_play_items(items, profile, tour, args, trace_path, out)))


async def _play_items(
    items: Sequence[Item],
    profile: Profile,
    tour: Tour,
    args: argparse.Namespace,
    trace_path: Callable[[int, Item], Path | None],
    out: Callable[[str], None],
) -> list[PlayResult]:
    from mentorguide.backends import backend_speech, open_backend

    clock = LoopClock()
    local_speech = None
    if args.speech != "robot":  # fail early (e.g. espeak-ng missing), before the robot
        local_speech = open_speech(
            args.speech, clock, wav=args.wav, notice=_say, words=not args.fast and not args.quiet
        )
    results: list[PlayResult] = []
    live = not args.fast and not args.quiet
    check = getattr(local_speech, "check_output", None)
    if callable(check):
        check()  # say "no audio device" now, before the live view owns the terminal
    link = _ConsoleLink.open(args, profile, tour, clock, out)  # a busy port: before the robot
    try:
        async with (
            open_foxglove(args.foxglove, profile, tour) as foxglove,
            open_backend(args.backend, profile, **robot_backend_options(args, "play")) as actuator,
            open_people(args, profile) as people,
            open_answer_llm(args) as llm,
        ):
            speech = local_speech or backend_speech(actuator, clock)
            if speech is None:
                raise BackendUnavailable(
                    f"backend '{args.backend}' has no speech service of its own; "
                    "use --speech model or --speech espeak, or --backend zenoh/ros"
                )
            link.serve_over(actuator)
            try:
                await _play_all(
                    items,
                    profile,
                    tour,
                    args,
                    trace_path,
                    out,
                    actuator,
                    speech,
                    clock,
                    link,
                    results,
                    live,
                    foxglove,
                    people,
                    llm,
                )
            finally:
                await link.drain()
    finally:
        await link.aclose()
    return results


async def _play_all(
    items: Sequence[Item],
    profile: Profile,
    tour: Tour,
    args: argparse.Namespace,
    trace_path: Callable[[int, Item], Path | None],
    out: Callable[[str], None],
    actuator: Any,
    speech: Any,
    clock: LoopClock,
    link: _ConsoleLink,
    results: list[PlayResult],
    live: bool,
    foxglove: Any,
    people: PeopleSource | None,
    llm: ChatClient | None,
) -> None:
    from mentorguide.backends import publish_trace

    for i, item in enumerate(items):
        if link.operator.stopped:
            break
        trace = Trace(clock.now)
        publish_trace(actuator, trace)  # live over the middleware when it can
        link.begin(trace, item)
        if foxglove is not None:
            foxglove.attach(trace)  # --foxglove: the same channels as an MCAP export
        view = LiveView(profile, title=item.title) if live else None
        if view is not None:
            trace.add_sink(view.on_trace)
        elif item.title:
            out(item.title)
        # the live view (when there is one) is on screen while the scenario plays
        shown: contextlib.AbstractAsyncContextManager[Any] = (
            view if view is not None else contextlib.nullcontext()
        )
        try:
            async with shown:
                result = await _play_one(
                    actuator,
                    item,
                    profile,
                    tour,
                    args,
                    trace,
                    clock,
                    speech,
                    view,
                    people,
                    llm,
                    link,
                )
        finally:
            link.operator.detach()
            path = trace_path(i, item)
            if path is not None:
                trace.write(path)
        results.append(result)


class _ConsoleLink:
    """The web console (``--console``) and the Zenoh operator key of one run, or neither."""

    def __init__(
        self,
        args: argparse.Namespace,
        profile: Profile,
        tour: Tour,
        clock: LoopClock,
        out: Callable[[str], None],
    ) -> None:
        from mentorguide.console.live import PlayOperator

        self.args = args
        self.profile = profile
        self.tour = tour
        self.clock = clock
        self.out = out
        self.operator = PlayOperator()
        self.console: Any = None
        self.feed: Any = None
        self.actuator: Any = None
        self._closers: list[Callable[[], Awaitable[None]]] = []

    @classmethod
    def open(
        cls,
        args: argparse.Namespace,
        profile: Profile,
        tour: Tour,
        clock: LoopClock,
        out: Callable[[str], None],
    ) -> _ConsoleLink:
        import asyncio

        from mentorguide.console.server import Console, RobotFeed, parse_address
        from mentorguide.console.state import Room

        self = cls(args, profile, tour, clock, out)
        robot = getattr(args, "robot", None) or _robot_id(profile)
        if getattr(args, "console", None) or args.backend == "zenoh":
            self.feed = RobotFeed(
                robot=robot,
                room=Room.from_tour(tour),
                now=clock.peek,
                handler=self.operator.handle,
                loop=asyncio.get_running_loop(),
            )
        if getattr(args, "console", None):
            host, port = parse_address(args.console)
            self.console = Console(token=args.token, title=f"mentorguide: {robot}")
            self.console.add_feed(self.feed)
            self.console.start(host, port, allow_remote=args.allow_remote, warn=_say)
            print(f"console: {self.console.url_with_token()}", flush=True)
        return self

    def serve_over(self, actuator: Any) -> None:
        """Take operator commands on the robot's Zenoh key too, as the tour does (a fleet's
        console relays its commands there), and answer late consoles' history queries."""
        if getattr(actuator, "session", None) is None or self.args.backend != "zenoh":
            return
        import asyncio

        from mentorguide.console.fleet import serve_history
        from mentorguide.console.live import start_consumer
        from mentorguide.guide.keys import subscribe_operator
        from mentorguide.operator import OperatorChannel

        self.actuator = actuator
        feed = self.feed
        channel = OperatorChannel()
        unsubscribe = subscribe_operator(actuator, channel)
        consumer = start_consumer(channel, self.operator)
        close_history = serve_history(actuator, lambda: feed.history())

        async def close() -> None:
            if unsubscribe is not None:
                unsubscribe()
            close_history()
            channel.close("the run has ended")
            await asyncio.sleep(0)  # let a result just decided go out
            consumer.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await consumer

        self._closers.append(close)

    def begin(self, trace: Trace, item: Item) -> None:
        if self.feed is None:
            return
        from mentorguide.console.live import header_for

        title = item.title.lstrip("▶ ")
        if "/" in title and " " not in title:  # a file path: its name is title enough
            title = Path(title).name
        header = self._header(trace, header_for)
        self.feed.begin(header, title=title)
        trace.add_sink(self.feed.publish)
        actuator = self.actuator
        if actuator is not None:  # tell a fleet's console that a scenario starts
            import json

            with contextlib.suppress(Exception):
                actuator.session.put(
                    actuator.keys.trace, json.dumps({**header, "title": title}).encode()
                )

    def _header(self, trace: Trace, header_for: Callable[..., dict[str, Any]]) -> dict[str, Any]:
        args = self.args
        return header_for(
            trace,
            profile=self.profile.name,
            system=args.system,
            seed=args.seed,
            clock="virtual"
            if args.fast
            else ("scaled" if getattr(args, "time_scale", None) else "real"),
            tour=self.tour.name,
            backend=args.backend,
        )

    async def drain(self) -> None:
        """Answer the Zenoh commands under way, then stop taking them (before the robot's
        session closes)."""
        for closer in self._closers:
            await closer()
        self._closers.clear()

    async def aclose(self) -> None:
        """Close the links; off the run's loop, so that a command being answered (whose
        reply comes back through this loop) is answered before the server stops."""
        import asyncio

        await self.drain()
        if self.console is not None:
            await asyncio.to_thread(self.console.stop)
            self.console = None


def _robot_id(profile: Profile) -> str:
    from mentorguide.backends.conversions.zenoh import robot_id

    return robot_id(profile.name)


async def _play_one(
    actuator: Any,
    item: Item,
    profile: Profile,
    tour: Tour,
    args: argparse.Namespace,
    trace: Trace,
    clock: LoopClock,
    speech: Any,
    view: LiveView | None,
    people: PeopleSource | None = None,
    llm: ChatClient | None = None,
    link: _ConsoleLink | None = None,
) -> PlayResult:
    commands = operator_commands(args)
    driver: asyncio.Future[None] | None = None

    def ready(player: Player) -> None:
        nonlocal driver
        if link is not None:
            link.operator.attach(player, trace)
        if not commands:
            return
        description = item.description or item.scenario.text
        language = item.language or detect_language(item.scenario.text)
        exhibit_id = item.exhibit_id or (tour.exhibit_ids[0] if tour.exhibit_ids else "exhibit")

        def context(said: str) -> AnswerContext:
            return AnswerContext(
                description, profile, tour, exhibit_id, narrative=said, language=language
            )

        flow = QuestionFlow(
            player, context, clock=clock, trace=trace, client=llm, timeout=args.answer_timeout
        )
        driver = asyncio.ensure_future(
            apply_commands(player, commands, flow=flow, clock=clock, trace=trace)
        )

    try:
        return await play_on(
            actuator,
            item.scenario,
            profile=profile,
            tour=tour,
            speech=speech,
            system=args.system,
            seed=args.seed,
            language=item.language,
            lead=args.lead,
            trace=trace,
            clock=clock,
            on_speech=view.on_speech if view is not None else None,
            people=people,
            player_ready=ready,
        )
    finally:
        if driver is not None:
            if not driver.done():
                driver.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await driver


def reader_gone() -> int:
    """stdout was closed by its reader (``| head``): stop printing, exit 0 quietly."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 0


def _run(args: argparse.Namespace) -> int:
    try:
        return _play(args)
    except BrokenPipeError:
        return reader_gone()


def _play(args: argparse.Namespace) -> int:
    try:
        source, name = read_scenario(args)
        profile, tour = load_profile_and_tour(args)  # the same as lint's
        profile = apply_same_instant(profile, args)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    if args.system not in available_systems():
        print(
            f"mentorguide play: error: system '{args.system}' is not available in this build; "
            f"available: {', '.join(available_systems()) or 'none'}",
            file=sys.stderr,
        )
        return 2
    scenario = parse(source, profile, tour)
    if scenario.has_errors and not args.repair:
        from mentorguide.cli.lint import format_diagnostic

        lines = source.splitlines()
        for d in scenario.errors:
            print(format_diagnostic(d, name, lines), file=sys.stderr)
        print(
            f"mentorguide play: refusing {name}: {len(scenario.errors)} error(s) "
            "(tags that would be dropped). Fix them (see `mentorguide lint`), or pass "
            "--repair to play the repaired scenario without those tags.",
            file=sys.stderr,
        )
        return 1
    changes = describe_changes(scenario)
    if changes:
        print(f"{name}: {len(changes)} tag(s) changed before playing:")
        for line in changes:
            print(line)
    for flag, out in (("--trace", args.trace), ("--timeline", args.timeline)):
        if out is not None and Path(out).is_dir():  # say so before the run, not after it
            print(
                f"mentorguide play: error: {flag} {out}: is a folder; give a file name, "
                f"e.g. {Path(out) / ('run.jsonl' if flag == '--trace' else 'run.html')}",
                file=sys.stderr,
            )
            return 2
    try:
        operator_commands(args)  # a bad --operator entry is refused before the run
        description = (
            args.description.read_text(encoding="utf-8") if args.description is not None else None
        )
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    item = Item(
        title=f"▶ {name}", scenario=scenario, language=args.language, description=description
    )
    try:
        results = play_items(
            [item], profile=profile, tour=tour, args=args, trace_path=lambda i, it: args.trace
        )
    except Terminated as cut:
        return fail_terminated("play", args.trace, cut)
    except KeyboardInterrupt:  # preempted and cleaned up as on SIGTERM; say what was kept
        return fail_terminated("play", args.trace, Terminated(ctrl_c=True))
    except (RobotLost, RobotBusy) as exc:
        return fail_robot("play", exc, args.trace)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    result = results[0]
    print()
    print("summary" + (" (preempted)" if result.preempted else ""))
    for line in summarize(result.trace.events).lines():
        print("  " + line)
    if args.trace is not None:
        print(f"trace written to {args.trace}")
    if args.timeline is not None:
        from mentorguide.experiment.timeline_html import write_timeline

        try:
            write_timeline(
                result.trace.events,
                args.timeline,
                profile,
                title=f"mentorguide play: {name}",
                text=scenario.text,
            )
        except OSError as exc:
            return fail(exc)
        print(f"timeline written to {args.timeline} (open it in a browser)")
    return 0
