"""Every command's ``--help``: examples, exit codes, and the defaults of its options.

One table (:data:`EXAMPLES`, :data:`EXIT_CODES`) that ``build_parser`` applies to each
subcommand after it registered itself, so a command module only describes its options;
docs/cli.md lists the same examples and codes (a test holds the two together).
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping

__all__ = ["EXAMPLES", "EXIT_CODES", "HelpFormatter", "decorate", "epilog", "markdown"]

_ROBOT_CODES: tuple[tuple[int, str], ...] = (
    (0, "done"),
    (2, "bad input or setup: a file, a flag, a backend or robot that is not there"),
    (3, "the robot was lost mid-run (done reason robot_lost)"),
    (4, "the robot is owned by another controller"),
    (130, "interrupted (Ctrl-C): preempted, safe state, trace written"),
    (143, "terminated (SIGTERM): handled like Ctrl-C"),
)

EXIT_CODES: Mapping[str, tuple[tuple[int, str], ...]] = {
    "demo": _ROBOT_CODES,
    "tour": _ROBOT_CODES,
    "play": (
        _ROBOT_CODES[0],
        (1, "refused: the scenario has errors (fix them, or pass --repair)"),
        *_ROBOT_CODES[1:],
    ),
    "lint": (
        (0, "no error (warnings are fine)"),
        (1, "errors (tags play would drop); with --strict-conflicts also predictions"),
        (2, "the file, the profile or the tour cannot be read"),
    ),
    "generate": (
        (0, "a scenario was generated and printed"),
        (2, "bad input: a path, a flag, a profile, a URL with user:pass@"),
        (3, "the LLM failed: a fallback scenario (stored, hand-written or offline) was printed"),
    ),
    "experiment": (
        (0, "done, every trace keeps the SPEC invariants"),
        (1, "done, but some trace breaks an invariant (listed on stderr)"),
        (2, "bad input: the corpus, the profile, --seeds"),
    ),
    "metrics": (
        (0, "done"),
        (2, "a file is not a trace (named with its line), or cannot be read or written"),
    ),
    "export": (
        (0, "written"),
        (2, "bad input: not a trace, an unknown format, the export extra missing"),
    ),
    "sim-robot": (
        (0, "stopped by Ctrl-C or SIGTERM"),
        (2, "bad setup: profile, tour, endpoint, a non-loopback one without --allow-remote"),
    ),
    "watch": (
        (0, "the scenario's done (--until-done), or Ctrl-C / SIGTERM"),
        (2, "bad setup: the Zenoh extra missing, no router at the endpoint"),
    ),
    "replay": (
        (0, "served until Ctrl-C or SIGTERM, or --at printed the state"),
        (
            2,
            "bad input: not a trace, no such --wav, the console extra missing, a busy port "
            "or a non-loopback address without --allow-remote",
        ),
    ),
    "console": (
        (0, "stopped by Ctrl-C or SIGTERM"),
        (
            2,
            "bad setup: no router at the endpoint, the console or Zenoh extra missing, a busy "
            "port or a non-loopback address without --allow-remote",
        ),
    ),
    "router": (
        (0, "stopped by Ctrl-C or SIGTERM"),
        (
            2,
            "bad setup: a busy or bad endpoint, a non-loopback one without --allow-remote, "
            "a --zenoh-config file that is missing or not a Zenoh configuration",
        ),
    ),
}
"""Each command's exit codes with their meaning."""

EXAMPLES: Mapping[str, tuple[str, ...]] = {
    "demo": (
        "mentorguide demo                      # real time, live view, operator keys",
        "mentorguide demo --fast --out /tmp/demo",
    ),
    "tour": (
        "mentorguide tour --fast --trace tour.jsonl",
        "mentorguide tour src/mentorguide/data/corpus --exhibits soft_gripper,exoskeleton",
    ),
    "play": (
        "echo 'Hello <facial:joy> there.' | mentorguide play - --fast",
        "mentorguide play scenario.txt                      # real time, live view",
        "mentorguide play scenario.txt --fast --trace run.jsonl --timeline run.html",
    ),
    "lint": (
        "mentorguide lint scenario.txt",
        "mentorguide lint scenario.txt --simulate          # also: what play would drop",
        "mentorguide lint scenario.txt --json",
    ),
    "generate": (
        'mentorguide generate "Pixel is a robot dog that walks on four legs." | '
        "mentorguide play - --fast",
        "mentorguide generate src/mentorguide/data/corpus/soft_gripper --llm openai \\\n"
        "      --base-url http://127.0.0.1:11434/v1 --model llama3 --store scenarios/",
    ),
    "experiment": (
        "mentorguide experiment                            # the bundled corpus, 5 seeds",
        "mentorguide experiment --seeds 1 --out results/   # traces, CSVs, report.html",
        "mentorguide experiment --json",
    ),
    "metrics": (
        "mentorguide metrics run.jsonl",
        "mentorguide metrics a.jsonl b.jsonl --json",
        "mentorguide metrics run.jsonl --timeline run.html",
    ),
    "export": (
        "mentorguide export run.jsonl --to run.mcap        # Foxglove",
        "mentorguide export run.jsonl --to run.eaf         # ELAN",
    ),
    "sim-robot": ("mentorguide sim-robot --zenoh tcp/127.0.0.1:7447",),
    "watch": ("mentorguide watch --until-done",),
    "replay": (
        "mentorguide replay run.jsonl                      # open the URL it prints",
        "mentorguide replay run.jsonl --wav run.wav --console 127.0.0.1:8766",
        "mentorguide replay run.jsonl --at 12.5            # the state at 12.5 s, as JSON",
    ),
    "console": ("mentorguide console --zenoh tcp/127.0.0.1:7447 --console 8765",),
    "router": (
        "mentorguide router --listen tcp/127.0.0.1:7447",
        "mentorguide router --listen tls/192.168.1.10:7447 --allow-remote --zenoh-config tls.json5",
    ),
}
"""A few command lines for each command, as a reader would type them."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the epilog's layout and shows an option's default when its help does not
    say it already (``None``, ``False`` and empty defaults are not shown)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default is None
            or default is False
            or default is argparse.SUPPRESS
            or default == []
            or action.option_strings == []
            or isinstance(action, argparse._HelpAction)
        ):
            return action.help
        return f"{text} (default: %(default)s)"


def epilog(command: str) -> str:
    """The examples and exit codes of ``command``, as the end of its ``--help``."""
    lines = ["examples:"]
    lines += [f"  {example}" for example in EXAMPLES.get(command, ())]
    lines.append("")
    lines.append("exit codes:")
    lines += [f"  {code:>3}  {meaning}" for code, meaning in EXIT_CODES.get(command, ())]
    lines.append("")
    lines.append("All commands and codes: docs/cli.md.")
    return "\n".join(lines)


def markdown() -> str:
    """Every command's examples and exit codes as the Markdown of docs/cli.md."""
    out: list[str] = []
    for command, codes in EXIT_CODES.items():
        out += [f"### `mentorguide {command}`", "", "```"]
        out += list(EXAMPLES.get(command, ()))
        out += ["```", "", "| exit code | meaning |", "|---|---|"]
        out += [f"| {code} | {meaning} |" for code, meaning in codes]
        out.append("")
    return "\n".join(out)


def decorate(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Give every registered subcommand its examples, exit codes and shown defaults."""
    for name, parser in subparsers.choices.items():
        if name not in EXIT_CODES:
            continue
        parser.formatter_class = HelpFormatter
        extra = epilog(name)
        parser.epilog = f"{parser.epilog}\n\n{extra}" if parser.epilog else extra
