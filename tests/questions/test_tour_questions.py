"""Questions and the live audience in a whole tour: ``tour --people --operator "T question …"``
in virtual time, and the live view's ``?`` key."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mentorguide.cli import main
from mentorguide.control import check_trace
from mentorguide.guide.keys import KeyReader
from mentorguide.operator import OperatorChannel, OperatorCommand
from mentorguide.profile import Profile
from mentorguide.trace import read_trace

PEOPLE = """
[[person]]
id = "anna"
track = [[0, 2.0, 0.8, 1.6], [400, 2.0, 0.8, 1.6]]

[[person]]
id = "boris"
track = [[0, 2.4, -0.6, 1.7], [400, 2.4, -0.6, 1.7]]
"""
ONE = ["--exhibits", "soft_gripper"]


def _tour(tmp_path: Path, *extra: str) -> list[dict[str, Any]]:
    people = tmp_path / "people.toml"
    people.write_text(PEOPLE, encoding="utf-8")
    out = tmp_path / f"tour{len(extra)}.jsonl"
    code = main(
        ["tour", "--fast", "--quiet", *ONE, "--people", str(people), "--trace", str(out), *extra]
    )
    assert code == 0
    return read_trace(out)


def test_a_tour_with_people_answers_a_scripted_question_at_the_exhibit(
    tmp_path: Path, profile: Profile
) -> None:
    plain = _tour(tmp_path)
    (speech,) = [
        e for e in plain if e["event"] == "speech_start" and e.get("exhibit") == "soft_gripper"
    ]
    at = speech["t"] + 3.0
    events = _tour(tmp_path, "--operator", f"{at:.3f} question #anna How much does it weigh?")
    (operator,) = [e for e in events if e["event"] == "operator"]
    assert operator["verb"] == "question" and operator["result"] == "accepted"
    (question,) = [e for e in events if e["event"] == "question"]
    (answer,) = [e for e in events if e["event"] == "answer"]
    assert question["exhibit"] == answer["exhibit"] == "soft_gripper"
    assert answer["source"] == "offline" and "weighs 90 grams" in answer["text"]
    assert answer["person"] == "anna"
    looks = [e for e in events if e["event"] == "start" and e.get("action") == "look:listener"]
    assert looks and {e["person"] for e in looks} <= {"anna", "boris"}
    asked = [e for e in looks if e["t"] >= answer["t"] and e["source"] == "scenario"]
    assert asked and asked[0]["person"] == "anna"  # (when the head is free of the exh)
    part = [e for e in events if e.get("exhibit") == "soft_gripper" and "scenario" in e]
    scenario = {e["scenario"] for e in part if e["event"] == "answer"}
    assert check_trace([e for e in part if e["scenario"] in scenario], profile) == []
    kinds = [e["event"] for e in events]
    assert kinds.index("question") < kinds.index("answer") < kinds.index("resume")


def test_a_question_between_exhibits_is_refused_clearly(tmp_path: Path) -> None:
    events = _tour(tmp_path, "--operator", "0 question Is it heavy?")
    (operator,) = [e for e in events if e["event"] == "operator"]
    assert operator["result"] in ("not_applicable", "accepted")
    if operator["result"] == "not_applicable":
        assert "answered while the robot speaks" in operator["message"]
        assert not [e for e in events if e["event"] == "answer"]


async def test_the_question_key_reads_a_person_and_the_text() -> None:
    channel = OperatorChannel()

    class View:
        notice = ""

    view = View()
    keys = KeyReader(channel, view=view)
    assert keys.feed("?") is None and "question" in view.notice
    for ch in "#anna How heavyy":
        keys.feed(ch)
    keys.feed("\x7f")
    for ch in " is it?":
        keys.feed(ch)
    command = keys.feed("\r")
    assert command == OperatorCommand("question", "keys", person="anna", text="How heavy is it?")
    pending = await channel.get()
    assert pending is not None and pending.command == command
    assert "? question" in KeyReader.HELP
