"""``mentorguide lint FILE``: check a scenario against a robot profile (and a tour).

Compiler-style output, one diagnostic per block::

    scenario.txt:1:501: error[unknown-name]: unknown facial 'excited'; ...
      | ... know the answer? <facial:excited> <anim:both_arms;clap;2> Twelve ...
      |                      ^
      = fix: <facial:joy>

Exit code 0 when there is no error-level diagnostic, 1 otherwise, 2 when the file, the
profile or the tour cannot be read. ``--json`` prints one object with the spoken text,
the tags and the diagnostics instead.

``--simulate`` also plays the scenario in virtual time with the code ``play --fast``
runs (:func:`mentorguide.predict.simulate`) and reports, at each tag, what the run would
do to it: ``warning[ignored]``, ``warning[delayed]``, ``warning[interrupted]``, with the
cause, the rule, the word and the times, then a one-line total (``--json``: a
``predictions`` list). Predictions change the exit code only with ``--strict-conflicts``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from typing import Any

from mentorguide.cli._common import (
    add_limit_args,
    add_profile_args,
    add_same_instant_arg,
    apply_same_instant,
    fail,
    load_profile_and_tour,
    read_scenario,
)
from mentorguide.errors import MentorguideError
from mentorguide.language import Anim, Diagnostic, Pause, Pose, Scenario, parse
from mentorguide.profile import Profile

__all__ = ["SYSTEM_NAMES", "format_diagnostic", "register", "scenario_json"]

SYSTEM_NAMES = ("multiagent", "baseline")
"""The controlling systems ``--system`` offers: :data:`mentorguide.player.SYSTEMS`'s
names, spelt out so that a lint does not import the player (and asyncio with it);
a test keeps the two equal."""

_WINDOW_BEFORE = 40
_WINDOW_AFTER = 50

_NO_PLUGINS = "PYDANTIC_DISABLE_PLUGINS"
"""Set to ``1`` while a lint runs, unless the user set it: pydantic then skips its plugin
scan (``importlib.metadata.entry_points`` over every installed distribution, ~3 % of a
lint). Set it empty to keep plugins (docs/scenario-language.md)."""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "lint",
        help="check a scenario's tags against a robot profile",
        description=(
            "Parse a scenario file, validate and repair its tags against the robot "
            "profile (and the tour, for exhibit ids), and report every repair (warning) "
            "and every dropped tag (error). Exit 0 without errors, 1 with errors, "
            "2 when a file cannot be read. Reference: docs/scenario-language.md."
        ),
    )
    parser.add_argument("file", metavar="FILE", help="scenario text file ('-' for stdin)")
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object (text, tags, diagnostics)"
    )
    parser.add_argument(
        "--format",
        choices=("multiagent", "baseline"),
        default="multiagent",
        help="baseline: also check the baseline annotation format (exactly one emotion tag "
        "and one other action tag per sentence), an error per sentence that breaks it",
    )
    add_profile_args(parser)
    sim = parser.add_argument_group("simulate before playing (docs/predict.md)")
    sim.add_argument(
        "--simulate",
        action="store_true",
        help="play in virtual time as `play --fast` would and report every tag that "
        "would be ignored, delayed or interrupted",
    )
    sim.add_argument(
        "--system",
        choices=SYSTEM_NAMES,
        default="multiagent",
        help="controlling system to simulate (default: multiagent)",
    )
    sim.add_argument("--seed", type=int, default=0, help="seed for every random choice")
    sim.add_argument(
        "--lead", type=float, default=0.0, help="as `play --lead`: long actions sent early"
    )
    add_same_instant_arg(sim)
    sim.add_argument(
        "--strict-conflicts",
        action="store_true",
        help="with --simulate: exit 1 when any tag would be ignored, delayed or interrupted",
    )
    add_limit_args(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    ours = _NO_PLUGINS not in os.environ  # the user's setting wins
    if ours:
        os.environ[_NO_PLUGINS] = "1"
    try:
        return _lint(args)
    finally:
        if ours:
            os.environ.pop(_NO_PLUGINS, None)


def _lint(args: argparse.Namespace) -> int:
    try:
        source, name = read_scenario(args)
        profile, tour = load_profile_and_tour(args)  # the tour play uses (--tour or bundled)
        if args.simulate:
            profile = apply_same_instant(profile, args)
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    scenario = parse(source, profile, tour)
    if args.format == "baseline":
        from mentorguide.language.baseline import check_baseline

        extra = check_baseline(scenario, profile)
        if extra:
            merged = sorted((*scenario.diagnostics, *extra), key=lambda d: (d.line, d.col))
            scenario = dataclasses.replace(scenario, diagnostics=tuple(merged))
    simulation = None
    if args.simulate:
        from mentorguide.predict import simulate

        simulation = simulate(
            scenario, profile=profile, tour=tour, system=args.system, seed=args.seed,
            lead=args.lead,
        )  # fmt: skip
    if args.json:
        obj = scenario_json(scenario, profile)
        if simulation is not None:
            obj["predictions"] = [p.to_dict() for p in simulation.predictions]
            obj["simulation"] = {
                "system": args.system,
                "seed": args.seed,
                "duration": round(simulation.duration, 6),
                "tags": simulation.tags,
                **simulation.counts(),
            }
        import json  # --json only

        print(json.dumps(obj, ensure_ascii=False, indent=2))
    else:
        lines = source.split("\n")
        for d in scenario.diagnostics:
            print(format_diagnostic(d, name, lines))
        if simulation is not None:
            for p in simulation.predictions:
                print(format_diagnostic(p.diagnostic(), name, lines))
        errors = len(scenario.errors)
        warnings = len(scenario.warnings)
        print(
            f"{name}: {len(scenario.tags)} valid tag{'s' * (len(scenario.tags) != 1)}, "
            f"{errors} error{'s' * (errors != 1)}, {warnings} warning{'s' * (warnings != 1)}"
        )
        if simulation is not None:
            print(
                f"{name}: simulated {simulation.duration:.1f} s ({args.system}, seed "
                f"{args.seed}): {simulation.summary()}"
            )
    if scenario.has_errors:
        return 1
    if simulation is not None and args.strict_conflicts and simulation.predictions:
        return 1
    return 0


def format_diagnostic(d: Diagnostic, name: str, lines: list[str]) -> str:
    """``file:line:col: severity[code]: message``, the source line (a window of it) and a caret."""
    out = [d.format(name)]
    if 1 <= d.line <= len(lines):
        line = lines[d.line - 1].rstrip("\r")
        col = max(1, d.col) - 1
        lo = max(0, col - _WINDOW_BEFORE)
        hi = min(len(line), col + _WINDOW_AFTER)
        prefix = "..." if lo > 0 else ""
        suffix = "..." if hi < len(line) else ""
        excerpt = prefix + line[lo:hi].replace("\t", " ") + suffix
        out.append(f"  | {excerpt}")
        out.append("  | " + " " * (len(prefix) + col - lo) + "^")
    if d.fix is not None:
        out.append(f"  = fix: {d.fix}")
    return "\n".join(out)


def _agent(action: Any, profile: Profile | None) -> str | None:
    if isinstance(action, (Pose, Anim)):
        return str(action.agent)
    if isinstance(action, Pause) or profile is None:
        return None
    return profile.tag_agent(action.type)


def scenario_json(scenario: Scenario, profile: Profile | None) -> dict[str, Any]:
    """The ``--json`` object: ``text``, ``tags`` and ``diagnostics`` (issue 2's layout)."""
    return {
        "text": scenario.text,
        "tags": [
            {
                "type": t.action.type,
                "params": list(t.action.params()),
                "canonical": t.action.render(),
                "agent": _agent(t.action, profile),
                "offset": t.offset,
                "line": t.line,
                "col": t.col,
            }
            for t in scenario.tags
        ],
        "diagnostics": [d.to_dict() for d in scenario.diagnostics],
    }
