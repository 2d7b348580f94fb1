"""Helpers shared by subcommands: loading a profile and a tour from CLI flags."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mentorguide._files import MAX_LINE_CHARS, MAX_SCENARIO_BYTES, read_stdin, read_text_file
from mentorguide._secrets import scrub
from mentorguide.errors import MentorguideError, ScenarioError
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Tour, load_tour

__all__ = [
    "add_limit_args",
    "add_profile_args",
    "add_same_instant_arg",
    "apply_same_instant",
    "byte_size",
    "fail",
    "load_profile_and_tour",
    "read_scenario",
]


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
        "--tour", type=Path, default=None, help="tour TOML file (exhibit and audience positions)"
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


def load_profile_and_tour(args: argparse.Namespace) -> tuple[Profile, Tour | None]:
    profile = load_profile(args.profile)
    tour = load_tour(args.tour) if getattr(args, "tour", None) else None
    return profile, tour


def fail(exc: MentorguideError | OSError) -> int:
    """Print an error for a person (secrets scrubbed) and return exit code 2."""
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        # `[Errno 2] No such file or directory: 'x'` reads like a crash; name the path first
        text = f"{exc.filename}: {exc.strerror.lower()}"
    else:
        text = str(exc)
    print(f"mentorguide: error: {scrub(text)}", file=sys.stderr)
    return 2
