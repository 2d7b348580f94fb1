"""Helpers shared by subcommands: profile and tour flags, Zenoh security flags, exit codes.

Exit codes of the commands that drive a robot (``play``, ``demo``; docs/backends.md):

====  =====================================================================
0     done
1     refused: the scenario has errors (``play`` without ``--repair``)
2     bad input or setup: a file, a flag, a backend that is not there
3     the robot was lost mid-run (``done`` reason ``robot_lost``)
4     the robot is owned by another controller (SPEC §12)
130   interrupted (Ctrl-C): preempted, safe state, trace written
143   terminated (SIGTERM): the same as Ctrl-C
====  =====================================================================
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Coroutine
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from mentorguide._files import MAX_LINE_CHARS, MAX_SCENARIO_BYTES, read_stdin, read_text_file
from mentorguide.errors import (
    GenerationError,
    MentorguideError,
    RobotBusy,
    RobotLost,
    ScenarioError,
)
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Tour, bundled_corpus_path, load_tour

if TYPE_CHECKING:
    from mentorguide.generation.llm import OpenAIChatClient

__all__ = [
    "EXIT_INTERRUPTED",
    "EXIT_ROBOT_BUSY",
    "EXIT_ROBOT_LOST",
    "EXIT_TERMINATED",
    "Terminated",
    "add_backend_args",
    "add_limit_args",
    "add_llm_args",
    "add_profile_args",
    "add_same_instant_arg",
    "add_zenoh_security_args",
    "apply_same_instant",
    "byte_size",
    "fail",
    "fail_robot",
    "fail_terminated",
    "llm_client",
    "llm_url_refusal",
    "load_profile_and_tour",
    "read_scenario",
    "robot_backend_options",
    "scenario_tour",
    "seconds",
    "until_terminated",
    "warn_remote",
    "zenoh_security_options",
]

EXIT_ROBOT_LOST = 3
"""Exit code: the robot went away mid-run."""

EXIT_ROBOT_BUSY = 4
"""Exit code: another controller owns the robot."""

EXIT_TERMINATED = 128 + 15
"""Exit code after SIGTERM (143), the shell's convention (``signal`` is imported where a
handler is set: a lint never needs it)."""

T = TypeVar("T")


EXIT_INTERRUPTED = 128 + 2
"""Exit code after Ctrl-C (130): SIGINT is 2."""


class Terminated(Exception):
    """SIGTERM (or, with ``ctrl_c``, Ctrl-C) arrived; the run was preempted and cleaned
    up (not an error of mentorguide's, so not a :class:`MentorguideError`).

    ``safe`` says whether every limb was sent its safe pose in the end (False: it could
    not be, the robot being lost or unreachable); ``None`` when the run does not tell.
    """

    def __init__(self, message: str = "terminated by SIGTERM", *, ctrl_c: bool = False) -> None:
        super().__init__(message)
        self.ctrl_c = ctrl_c
        self.safe: bool | None = None


async def until_terminated(main: Coroutine[Any, Any, T]) -> T:
    """Await ``main``; SIGTERM cancels it as Ctrl-C does (every ``finally`` runs: the
    player preempts and moves to the safe pose, traces are written, sessions closed),
    then :class:`Terminated` is raised instead of the cancellation."""
    import asyncio  # here: lint and the other loop-free commands never import asyncio
    import signal

    loop = asyncio.get_running_loop()
    task = asyncio.current_task()
    got: list[int] = []

    def on_sigterm() -> None:
        got.append(signal.SIGTERM)
        if task is not None:
            task.cancel()

    try:
        loop.add_signal_handler(signal.SIGTERM, on_sigterm)
    except (NotImplementedError, RuntimeError, ValueError):  # no signals here (thread, OS)
        return await main
    try:
        return await main
    except asyncio.CancelledError:
        if not got:
            raise
        if task is not None:
            task.uncancel()
        raise Terminated("terminated by SIGTERM") from None
    finally:
        loop.remove_signal_handler(signal.SIGTERM)


def seconds(text: str) -> float:
    """An argparse type: a number of seconds, at least 0 (argparse names the flag)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected seconds, a number >= 0 (got {text!r})"
        ) from None
    if not 0 <= value < float("inf"):  # also rejects nan
        raise argparse.ArgumentTypeError(f"expected seconds >= 0 (got {text})")
    return value


def byte_size(text: str) -> int:
    """An argparse type: a positive size, ``65536``, ``64K`` or ``2M`` (powers of 1024)."""
    units = {"k": 1024, "m": 1024**2, "g": 1024**3}
    body = text.strip().lower().removesuffix("b")
    factor = units.get(body[-1:], 1)
    number = body[:-1] if body[-1:] in units else body
    try:
        value = int(float(number) * factor)
    except (ValueError, OverflowError):
        raise argparse.ArgumentTypeError(
            f"expected a size such as 1048576, 64K or 2M (got {text!r})"
        ) from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a size > 0 (got {text!r})")
    return value


def add_limit_args(parser: argparse.ArgumentParser) -> None:
    """``--max-bytes`` and ``--max-line``: the scenario size limits of SPEC §2."""
    parser.add_argument(
        "--max-bytes",
        type=byte_size,
        default=MAX_SCENARIO_BYTES,
        metavar="BYTES",
        help="refuse a scenario file larger than this (default: 1M)",
    )
    parser.add_argument(
        "--max-line",
        type=byte_size,
        default=MAX_LINE_CHARS,
        metavar="CHARS",
        help="refuse a scenario with a longer line (default: 64K characters)",
    )


def read_scenario(args: argparse.Namespace) -> tuple[str, str]:
    """The scenario text and its name from ``args.file`` ('-' = stdin), within the limits.

    Raises :class:`~mentorguide.errors.ScenarioError` naming the file and what is wrong:
    missing, a folder, a pipe, a device, too big, a too long line, not UTF-8.
    """
    max_bytes: int = getattr(args, "max_bytes", MAX_SCENARIO_BYTES)
    max_line: int = getattr(args, "max_line", MAX_LINE_CHARS)
    if args.file == "-":
        text = read_stdin(
            what="scenario",
            error=ScenarioError,
            max_bytes=max_bytes,
            max_line=max_line,
            bytes_option="--max-bytes",
            line_option="--max-line",
        )
        return text, "<stdin>"
    text = read_text_file(
        args.file,
        what="scenario text file",
        error=ScenarioError,
        hint="or '-' to read stdin",
        max_bytes=max_bytes,
        max_line=max_line,
        bytes_option="--max-bytes",
        line_option="--max-line",
    )
    return text, str(args.file)


def add_profile_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--profile",
        default="mentor1",
        help="robot profile: a bundled name or a TOML file (default: mentor1)",
    )
    parser.add_argument(
        "--tour",
        type=Path,
        default=None,
        help="tour TOML file: exhibit and audience positions (default: the bundled laboratory "
        "tour)",
    )


def add_same_instant_arg(parser: argparse._ActionsContainer) -> None:
    parser.add_argument(
        "--same-instant",
        choices=("together", "sequential"),
        default=None,
        help="tags of one word: decided together, highest priority first (SPEC §4 rule 6), "
        "or one by one as in the paper (default: the profile's [control] same_instant)",
    )


def apply_same_instant(profile: Profile, args: argparse.Namespace) -> Profile:
    """The profile with ``--same-instant`` applied (unchanged without the flag)."""
    mode = getattr(args, "same_instant", None)
    if mode is None or mode == profile.control.same_instant:
        return profile
    return profile.with_control(same_instant=mode)


def load_profile_and_tour(args: argparse.Namespace) -> tuple[Profile, Tour]:
    """The profile and the tour a command checks and plays a scenario against: ``--tour``,
    else the bundled laboratory tour. ``lint`` and ``play`` both take them from here, so
    a scenario lint passes is one play accepts (exhibit ids included)."""
    profile = load_profile(args.profile)
    return profile, scenario_tour(args)


def scenario_tour(args: argparse.Namespace) -> Tour:
    """``--tour FILE``, else the bundled laboratory tour (what ``play`` uses)."""
    path = getattr(args, "tour", None)
    return load_tour(path if path else bundled_corpus_path() / "tour.toml")


def fail(exc: MentorguideError | OSError) -> int:
    """Print an error for a person (secrets scrubbed) and return exit code 2."""
    from mentorguide._secrets import scrub  # on error only: a clean lint never needs it

    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        # `[Errno 2] No such file or directory: 'x'` reads like a crash; name the path first
        text = f"{exc.filename}: {exc.strerror.lower()}"
    else:
        text = str(exc)
    print(f"mentorguide: error: {scrub(text)}", file=sys.stderr)
    return 2


def add_backend_args(parser: argparse.ArgumentParser, robot_default: str) -> None:
    """``--backend``, ``--zenoh-endpoint`` and ``--robot ID`` (``robot_default`` says what
    no ``--robot`` means): which robot a command drives (:func:`robot_backend_options`)."""
    parser.add_argument(
        "--backend",
        default="sim",
        choices=("sim", "zenoh", "ros"),
        help="robot backend (default: sim, the in-process simulated robot)",
    )
    parser.add_argument(
        "--zenoh-endpoint", default=None, help="Zenoh endpoint, e.g. tcp/127.0.0.1:7447"
    )
    parser.add_argument(
        "--robot",
        default=None,
        metavar="ID",
        help="robot id: its Zenoh key prefix mentorguide/ID, or its ROS namespace "
        f"(default: {robot_default})",
    )


def robot_backend_options(
    args: argparse.Namespace, command: str, zenoh_robot: str | None = None
) -> dict[str, Any]:
    """``open_backend``'s options for ``--backend zenoh`` or ``ros`` (none for ``sim``):
    the endpoint, the robot's key (``zenoh_robot`` without ``--robot``; None: the
    profile's) or ROS namespace, the controller's name in another's refusal (``command``
    unless ``args.command`` says), the security flags."""
    options: dict[str, Any] = {}
    robot = getattr(args, "robot", None)
    if args.backend == "zenoh":
        from mentorguide.backends.zenoh import DEFAULT_ENDPOINT

        endpoint = args.zenoh_endpoint or DEFAULT_ENDPOINT
        options["endpoint"] = endpoint
        options["controller_name"] = (
            f"mentorguide {getattr(args, 'command', None) or command} (pid {os.getpid()})"
        )
        options.update(zenoh_security_options(args))
        warn_remote(args, endpoint)
        if robot or zenoh_robot:
            options["robot"] = robot or zenoh_robot
    elif args.backend == "ros":
        options["allow_remote"] = bool(getattr(args, "allow_remote", False))
        if robot:
            options["namespace"] = robot
    return options


def add_llm_args(parser: argparse._ActionsContainer) -> None:
    """``--model``, ``--base-url``, ``--api-key-env``, ``--timeout`` and ``--retries``: the
    OpenAI-compatible LLM that generates scenarios (:func:`llm_client`)."""
    from mentorguide.generation.llm import DEFAULT_BASE_URL, DEFAULT_MODEL

    parser.add_argument(
        "--model", default=DEFAULT_MODEL, help=f"LLM model (default {DEFAULT_MODEL})"
    )
    parser.add_argument(
        "--base-url",
        default=os.environ.get("OPENAI_BASE_URL", DEFAULT_BASE_URL),
        help="OpenAI-compatible API root, e.g. http://127.0.0.1:11434/v1 (Ollama)",
    )
    parser.add_argument(
        "--api-key-env",
        default="OPENAI_API_KEY",
        help="environment variable holding the API key (default OPENAI_API_KEY)",
    )
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds per LLM request")
    parser.add_argument("--retries", type=int, default=3, help="retries on 429/5xx/timeouts")


def llm_url_refusal(args: argparse.Namespace) -> GenerationError | None:
    """Why ``--base-url`` is refused: a user name or password in it would go out as Basic
    auth instead of the key (None: it is fine)."""
    from mentorguide._secrets import url_has_userinfo  # LLM commands only

    if not url_has_userinfo(args.base_url):
        return None
    from mentorguide.generation.llm import public_url

    return GenerationError(
        f"--base-url {public_url(args.base_url)}: a user name or password in the URL "
        f"(user:pass@host) is refused: it would be sent as Basic auth instead of the "
        f"API key. Give the URL without it and put the key in the environment "
        f"variable {args.api_key_env} (--api-key-env)"
    )


def llm_client(args: argparse.Namespace, **options: Any) -> OpenAIChatClient:
    """The client of the :func:`add_llm_args` flags (``options``: more of its own)."""
    from mentorguide.generation.llm import OpenAIChatClient

    return OpenAIChatClient(
        args.base_url,
        args.model,
        api_key_env=args.api_key_env,
        timeout=args.timeout,
        max_retries=args.retries,
        backoff=0.5,
        **options,
    )


def add_zenoh_security_args(parser: argparse.ArgumentParser) -> None:
    """``--allow-remote`` and ``--zenoh-config FILE``, for every command that opens Zenoh."""
    parser.add_argument(
        "--allow-remote",
        action="store_true",
        help="accept a non-loopback Zenoh endpoint or ROS_IP (robot commands are not authenticated "
        "unless --zenoh-config sets TLS and access control; a warning is printed)",
    )
    parser.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="a Zenoh JSON5 configuration (TLS, access control, ...); mentorguide sets the "
        "mode, endpoints and scouting over it",
    )


def zenoh_security_options(args: argparse.Namespace) -> dict[str, Any]:
    """The backend options of those flags (``allow_remote``, ``config_file``)."""
    options: dict[str, Any] = {"allow_remote": bool(getattr(args, "allow_remote", False))}
    if getattr(args, "zenoh_config", None) is not None:
        options["config_file"] = args.zenoh_config
    return options


def warn_remote(args: argparse.Namespace, endpoint: str) -> None:
    """Before opening ``endpoint``: the warning for a non-loopback one (SPEC §12)."""
    if not getattr(args, "allow_remote", False):
        return  # the backend refuses it with the fix
    from mentorguide.backends.zenoh import remote_warning

    warning = remote_warning([endpoint], getattr(args, "zenoh_config", None))
    if warning is not None:
        print(f"mentorguide: {warning}", file=sys.stderr)


def fail_terminated(
    command: str, kept: Path | str | None = None, cut: Terminated | None = None
) -> int:
    """One line after SIGTERM or Ctrl-C saying what really happened — preempted; the limbs
    sent to the safe pose, or not (a lost robot cannot be moved); the trace written, and
    where — and the exit code (143 after SIGTERM, 130 after Ctrl-C)."""
    how = "interrupted (Ctrl-C)" if cut is not None and cut.ctrl_c else "terminated (SIGTERM)"
    if cut is not None and cut.safe is False:
        body = (
            "preempted, but the robot is lost or unreachable: no safe pose could be sent "
            "to its limbs (check the robot before going near it)"
        )
    else:
        body = "preempted, limbs sent to the safe pose"
    if kept is not None:
        where = f"; trace written to {kept}" if Path(kept).is_file() else f"; no trace at {kept}"
    else:
        where = ""
    print(f"mentorguide {command}: {how}: {body}{where}", file=sys.stderr)
    return EXIT_INTERRUPTED if cut is not None and cut.ctrl_c else EXIT_TERMINATED


def fail_robot(command: str, exc: RobotLost | RobotBusy, trace: Path | None = None) -> int:
    """One line for a lost or busy robot, and its exit code (3 or 4)."""
    from mentorguide._secrets import scrub

    if isinstance(exc, RobotLost):
        kept = f"; the trace is in {trace}" if trace is not None else ""
        print(
            f"mentorguide {command}: robot lost: {scrub(str(exc))}; speech stopped, run "
            f"ended 'robot_lost'{kept}",
            file=sys.stderr,
        )
        return EXIT_ROBOT_LOST
    print(f"mentorguide {command}: refused: {scrub(str(exc))}", file=sys.stderr)
    return EXIT_ROBOT_BUSY
