"""Every command's --help has examples, its exit codes and the defaults of its options;
docs/cli.md lists the same (issue 10: no examples, hidden defaults, exit codes for two
commands only)."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

import pytest

from mentorguide.cli import COMMAND_MODULES, build_parser
from mentorguide.cli._help import EXAMPLES, EXIT_CODES, markdown

COMMANDS = [name.replace("_", "-") for name in COMMAND_MODULES]
DOCS = Path(__file__).resolve().parents[2] / "docs"


def _subparser(command: str) -> argparse.ArgumentParser:
    parser = build_parser(command.replace("-", "_"))
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command]  # type: ignore[no-any-return]


def test_every_command_has_examples_and_exit_codes() -> None:
    missing = sorted(set(COMMANDS) - set(EXIT_CODES) | set(COMMANDS) - set(EXAMPLES))
    assert not missing, (
        f"{missing}: add the command's EXAMPLES and EXIT_CODES to src/mentorguide/cli/_help.py "
        "and regenerate docs/cli.md from mentorguide.cli._help.markdown()"
    )
    assert sorted(EXIT_CODES) == sorted(COMMANDS) == sorted(EXAMPLES)


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_examples_exit_codes_and_defaults(command: str) -> None:
    parser = _subparser(command)
    text = parser.format_help()
    assert "examples:" in text and "exit codes:" in text
    for example in EXAMPLES[command]:
        assert example.splitlines()[0] in text
    for code, _ in EXIT_CODES[command]:
        assert f"  {code:>3}  " in text
    for action in parser._actions:
        if not action.option_strings or isinstance(action, argparse._HelpAction):
            continue
        if action.default in (None, False, [], argparse.SUPPRESS):
            continue
        assert "default" in (parser._get_formatter()._get_help_string(action) or ""), (
            command,
            action.option_strings,
        )


@pytest.mark.parametrize("command", COMMANDS)
def test_examples_are_valid_command_lines(command: str) -> None:
    parser = build_parser(command.replace("-", "_"))
    for example in EXAMPLES[command]:
        line = example.replace("\\\n", " ").split("#")[0]
        runs = [shlex.split(part) for part in line.split(" | ")]
        ours = [argv for argv in runs if argv[:2] == ["mentorguide", command]]
        assert ours, example
        for argv in ours:
            args = parser.parse_args(argv[1:])  # a usage error would exit 2
            assert args.command == command


def test_docs_page_lists_the_same_examples_and_codes() -> None:
    page = (DOCS / "cli.md").read_text(encoding="utf-8")
    assert markdown() in page, "regenerate docs/cli.md from mentorguide.cli._help.markdown()"
    assert "[The command line](cli.md)" in (DOCS / "index.md").read_text(encoding="utf-8")
