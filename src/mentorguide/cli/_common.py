"""Helpers shared by subcommands: loading a profile and a tour from CLI flags."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mentorguide._secrets import scrub
from mentorguide.errors import MentorguideError
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Tour, load_tour

__all__ = [
    "add_profile_args",
    "add_same_instant_arg",
    "apply_same_instant",
    "fail",
    "load_profile_and_tour",
]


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
