"""``mentorguide play --operator "T question …"``: a scripted question from the command line."""

from __future__ import annotations

from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.control import check_trace
from mentorguide.profile import Profile
from mentorguide.trace import read_trace

SCENARIO = (
    "<facial:joy> Welcome to the laboratory. <anim:right_arm;wave;1> Our gripper is soft. "
    "It is made of silicone. <facial:surprise> It can hold an egg."
)


def test_play_answers_a_scripted_question_from_the_description(
    tmp_path: Path, profile: Profile
) -> None:
    scenario = tmp_path / "s.txt"
    scenario.write_text(SCENARIO, encoding="utf-8")
    description = tmp_path / "d.txt"
    description.write_text(
        "The gripper weighs two hundred grams. Its fingers are inflated by air.", "utf-8"
    )
    out = tmp_path / "run.jsonl"
    code = main(
        [
            "play",
            str(scenario),
            "--fast",
            "--trace",
            str(out),
            "--description",
            str(description),
            "--operator",
            "1 question 1 How much does it weigh?",
        ]
    )
    assert code == 0
    events = read_trace(out)
    kinds = [e["event"] for e in events]
    assert kinds.count("operator") == 1 and kinds.count("question") == 1
    assert (
        kinds.index("question")
        < kinds.index("pause")
        < kinds.index("answer")
        < kinds.index("resume")
    )
    (answer,) = [e for e in events if e["event"] == "answer"]
    assert (
        answer["text"] == "The gripper weighs two hundred grams." and answer["source"] == "offline"
    )
    assert check_trace(events, profile) == []


def test_a_bad_operator_entry_is_refused_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello.", encoding="utf-8")
    assert main(["play", str(scenario), "--fast", "--operator", "soon question hi"]) == 2
    assert "expected 'T COMMAND'" in capsys.readouterr().err
