"""``mentorguide play --people FILE``: the scripted audience from the command line."""

from __future__ import annotations

from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.trace import read_trace

PEOPLE = """
[[person]]
id = "anna"
track = [[0, 2.0, 0.8, 1.6], [60, 2.0, 0.8, 1.6]]

[[person]]
id = "boris"
track = [[0, 2.2, -0.8, 1.7], [60, 2.2, -0.8, 1.7]]
"""


def test_play_with_people_looks_at_them(tmp_path: Path) -> None:
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello everybody. " * 8 + "<look:listener> Nice to meet you.", "utf-8")
    people = tmp_path / "people.toml"
    people.write_text(PEOPLE, encoding="utf-8")
    out = tmp_path / "run.jsonl"
    code = main(["play", str(scenario), "--fast", "--people", str(people), "--trace", str(out)])
    assert code == 0
    looks = [e for e in read_trace(out) if e["event"] == "start" and e["action"] == "look:listener"]
    assert looks and {e["person"] for e in looks} <= {"anna", "boris"}
    assert any(e["source"] == "scenario" for e in looks)


def test_play_with_a_bad_people_file_says_where(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello.", "utf-8")
    people = tmp_path / "people.toml"
    people.write_text('[[person]]\nid = "x"\ntrack = [[0, 1, 2]]\n', encoding="utf-8")
    assert main(["play", str(scenario), "--fast", "--people", str(people)]) == 2
    err = capsys.readouterr().err
    assert str(people) in err and "expected [t, x, y, z]" in err
