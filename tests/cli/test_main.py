"""The command line: every subcommand is present and ``--help`` works for each."""

from __future__ import annotations

import importlib

import pytest

from mentorguide.cli import COMMAND_MODULES, build_parser, main


@pytest.mark.parametrize("name", COMMAND_MODULES)
def test_every_command_module_exists_and_registers(name: str) -> None:
    import argparse

    module = importlib.import_module(f"mentorguide.cli.{name}")
    parser = argparse.ArgumentParser()
    subparsers = parser.add_subparsers()
    module.register(subparsers)
    command = name.replace("_", "-")
    assert list(subparsers.choices) == [command]  # one module, one command, its own name
    func = subparsers.choices[command].get_default("func")
    assert callable(func) and func.__module__ == module.__name__


@pytest.mark.parametrize("name", COMMAND_MODULES)
def test_help_for_each_command(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    command = name.replace("_", "-")
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert command in capsys.readouterr().out


def test_no_command_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out
    assert build_parser().prog == "mentorguide"


def test_only_the_command_line_freezes_what_it_imported(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A ``mentorguide`` process freezes the objects of its imports (gc.freeze: the
    collector never walks them again, at exit included); a caller's ``main([...])``
    leaves its process's collector as it was."""
    import gc
    import sys

    frozen = gc.get_freeze_count()
    assert main(["--version"]) == 0
    assert gc.get_freeze_count() == frozen and gc.isenabled()
    monkeypatch.setattr(sys, "argv", ["mentorguide", "--version"])
    try:
        assert main() == 0
        assert gc.get_freeze_count() > frozen and gc.isenabled()
    finally:
        gc.unfreeze()
    assert "mentorguide" in capsys.readouterr().out
