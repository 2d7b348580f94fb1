"""The ``mentorguide`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (taking the parsed
``argparse.Namespace`` and returning an exit code). ``main`` only assembles them.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys
from collections.abc import Sequence

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

COMMAND_MODULES: tuple[str, ...] = (
    "demo",
    "tour",
    "play",
    "lint",
    "generate",
    "experiment",
    "metrics",
    "export",
    "sim_robot",
    "watch",
    "replay",
    "console",
    "router",
)
"""Subcommand modules, in the order ``--help`` lists them."""


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line, or with ``only`` just that subcommand.

    ``main`` passes ``only`` when the first argument names a command, so that
    ``mentorguide lint`` imports the lint module and what it uses, not every command's
    dependencies (httpx, asyncio, the backends): a lint is a fraction of a second.
    """
    parser = argparse.ArgumentParser(
        prog="mentorguide",
        description="Speech-synchronised nonverbal behaviour for social robot tour guides.",
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES if only is None else (only,):
        try:
            module = importlib.import_module(f"mentorguide.cli.{name}")
        except ModuleNotFoundError as exc:  # a command still being built; tests require all
            if exc.name != f"mentorguide.cli.{name}":
                raise
            continue
        module.register(subparsers)
    from mentorguide.cli._help import decorate

    decorate(subparsers)  # examples, exit codes and defaults in every command's --help
    return parser


def _command_module(argv: Sequence[str]) -> str | None:
    """The module of the subcommand ``argv`` starts with, if it names one."""
    if not argv:
        return None
    name = argv[0].replace("-", "_")
    return name if name in COMMAND_MODULES else None


def main(argv: Sequence[str] | None = None) -> int:
    arguments = list(sys.argv[1:] if argv is None else argv)
    own_process = argv is None and gc.isenabled()  # the command line, not a caller's main()
    if own_process:
        gc.disable()  # importing makes no garbage worth a collection
    try:
        parser = build_parser(_command_module(arguments))
    finally:
        if own_process:
            # What was just imported lives until exit: the collector need not walk it
            # again, nor at exit (a lint: 803 M → 744 M instructions; docs/performance.md)
            gc.freeze()
            gc.enable()
    args = parser.parse_args(arguments)
    if args.version:
        from importlib.metadata import version

        print(f"mentorguide {version('mentorguide')}")
        return 0
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        code: int = func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `mentorguide metrics … | head`: the reader left, not an error
        sys.stderr.close()
        return 0
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
