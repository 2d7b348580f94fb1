"""``mentorguide metrics``: the errors a user meets first name the file and what it needs."""

from __future__ import annotations

from pathlib import Path

import pytest

from mentorguide.cli import main


def test_missing_trace_names_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "nope.jsonl"
    assert main(["metrics", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: no such file or directory" in err and "Errno" not in err


def test_a_scenario_is_not_a_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "s.txt"
    path.write_text("Hello <facial:joy> there.\n", encoding="utf-8")
    assert main(["metrics", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:1:" in err and "expected a JSONL trace" in err and "--trace" in err


def test_an_empty_file_is_not_a_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "empty.jsonl"
    path.write_text("", encoding="utf-8")
    assert main(["metrics", str(path)]) == 2
    err = capsys.readouterr().err
    assert "no trace events" in err and str(path) in err


def test_a_played_trace_gives_metrics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src, trace = tmp_path / "s.txt", tmp_path / "t.jsonl"
    src.write_text("Hello <anim:right_arm;wave;1> there. <facial:joy> Welcome!", encoding="utf-8")
    assert main(["play", str(src), "--fast", "--quiet", "--trace", str(trace)]) == 0
    capsys.readouterr()
    assert main(["metrics", str(trace)]) == 0
    out = capsys.readouterr().out
    assert "Scenario duration, s" in out and "Interrupted actions" in out


def test_a_binary_file_names_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "b.jsonl"
    path.write_bytes(b'{"t": 0, "event": "start"}\n\xf0\x28\x8c\x28\n')
    assert main(["metrics", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: not UTF-8 text" in err and "expected a JSONL trace" in err


def test_timeline_into_a_folder_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src, trace = tmp_path / "s.txt", tmp_path / "t.jsonl"
    src.write_text("Hello <facial:joy> there.", encoding="utf-8")
    assert main(["play", str(src), "--fast", "--quiet", "--trace", str(trace)]) == 0
    capsys.readouterr()
    assert main(["metrics", str(trace), "--timeline", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path}:" in err and "Traceback" not in err
