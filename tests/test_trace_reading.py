"""read_trace refuses bad traces with the file and the line (SPEC §7); metrics exits non-zero."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.clock import VirtualClock
from mentorguide.errors import MentorguideError, TraceError
from mentorguide.player.session import play_text
from mentorguide.profile import load_profile
from mentorguide.trace import read_trace


@pytest.fixture(scope="module")
def good_lines() -> list[str]:
    """A real trace of a short scenario, one JSON text per line (its header left out:
    the tests place a header themselves)."""
    profile = load_profile("mentor1")
    text = "Hello <anim:right_arm;wave;1> there <facial:joy> friends. <look:audience> Look."
    result = VirtualClock().run(play_text(text, profile=profile))
    return [json.dumps(e) for e in result.trace.events if e.get("event") != "header"]


def _write(tmp_path: Path, lines: list[str]) -> Path:
    path = tmp_path / "t.jsonl"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_a_good_trace_reads_back(tmp_path: Path, good_lines: list[str]) -> None:
    events = read_trace(_write(tmp_path, good_lines))
    assert [json.dumps(e) for e in events] == good_lines


def test_a_header_without_t_is_accepted_as_the_first_line_only(
    tmp_path: Path, good_lines: list[str]
) -> None:
    header = json.dumps({"event": "header", "schema": 2, "profile": "MENTOR-1"})
    assert read_trace(_write(tmp_path, [header, *good_lines]))[0]["event"] == "header"
    with pytest.raises(TraceError, match=r"t\.jsonl:3: the header must be the trace's first"):
        read_trace(_write(tmp_path, [*good_lines[:2], header, *good_lines[2:]]))


def _refused(tmp_path: Path, lines: list[str], line: int, words: str) -> None:
    path = _write(tmp_path, lines)
    with pytest.raises(TraceError) as info:
        read_trace(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}: "), message
    assert words in message
    assert isinstance(info.value, MentorguideError) and isinstance(info.value, ValueError)


def test_events_that_go_back_in_time_are_refused(tmp_path: Path, good_lines: list[str]) -> None:
    # was: a shuffled trace gave 25 actions instead of 59, a reversed one 0, exit 0
    times = [json.loads(line)["t"] for line in good_lines]
    back = next(i for i in range(1, len(times)) if times[i] > times[i - 1])
    swapped = list(good_lines)
    swapped[back - 1], swapped[back] = swapped[back], swapped[back - 1]
    _refused(tmp_path, swapped, back + 1, "goes back in time")
    back_times = times[::-1]
    first = next(i for i in range(1, len(back_times)) if back_times[i] < back_times[i - 1])
    _refused(tmp_path, good_lines[::-1], first + 1, "goes back in time")
    shuffled = list(good_lines)
    random.Random(3).shuffle(shuffled)
    with pytest.raises(TraceError, match="goes back in time"):
        read_trace(_write(tmp_path, shuffled))


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("t", "NaN", "not a number JSON allows"),
        ("t", "Infinity", "not a number JSON allows"),
        ("t", "null", "'t' must be a number"),
        ("t", '"1.5"', "'t' must be a number"),
        ("t", "true", "'t' must be a number"),
        ("resources", '"right_arm"', "'resources' must be a list of strings"),
        ("resources", "[1, 2]", "'resources' must be a list of strings"),
        ("priority", '"high"', "'priority' must be an integer"),
        ("agent", "[]", "'agent' must be a string"),
        ("event", "3", "needs an 'event' key holding a string"),
        ("t", "1" * 5000, "digits"),
        ("reason", "[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ],
)
def test_fields_of_the_wrong_type_are_refused(
    tmp_path: Path, good_lines: list[str], field: str, value: str, words: str
) -> None:
    # was: t NaN gave "duration nan", resources as a string 100 % idle, t null a TypeError
    # traceback, deep nesting a RecursionError, 5000 digits an error without file or line
    record = json.loads(good_lines[3])
    text = json.dumps({**record, field: "@@"}).replace('"@@"', value)
    _refused(tmp_path, [*good_lines[:3], text, *good_lines[4:]], 4, words)


def test_not_json_and_not_an_object_name_the_line(tmp_path: Path, good_lines: list[str]) -> None:
    _refused(tmp_path, [good_lines[0], "{oops"], 2, "not a JSON object")
    _refused(tmp_path, [good_lines[0], "[1, 2]"], 2, "a trace event is a JSON object")


@pytest.mark.parametrize(
    "bad",
    [
        '{"t": NaN, "event": "start"}',
        '{"t": null, "event": "start"}',
        '{"t": 1.0, "event": "start", "resources": "right_arm"}',
        '{"t": ' + "9" * 5000 + ', "event": "start"}',
        '{"t": 1.0, "event": "start", "x": ' + "[" * 50_000 + "]" * 50_000 + "}",
    ],
    ids=["nan", "null", "resources-string", "5000-digits", "deep"],
)
def test_metrics_refuses_a_bad_trace_with_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], good_lines: list[str], bad: str
) -> None:
    path = _write(tmp_path, [*good_lines[:2], bad, *good_lines[2:]])
    assert main(["metrics", str(path)]) == 2
    out, err = capsys.readouterr()
    assert f"{path}:3: " in err and "Traceback" not in err and out == ""


def test_metrics_refuses_a_reversed_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], good_lines: list[str]
) -> None:
    path = _write(tmp_path, good_lines[::-1])
    assert main(["metrics", str(path)]) == 2
    assert "goes back in time" in capsys.readouterr().err
