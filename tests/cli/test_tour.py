"""``mentorguide tour`` from the command line: summary, exit codes, bad input, outputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.trace import read_trace

TWO = ["--exhibits", "mentor1_robot,soft_gripper"]


def test_tour_fast_prints_the_summary_and_writes_the_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "tour.jsonl"
    code = main(["tour", "--fast", "--quiet", *TWO, "--operator", "30 skip", "--trace", str(trace)])
    assert code == 0
    out = capsys.readouterr().out
    assert "summary: tour completed" in out
    assert "mentor1_robot" in out and "skipped" in out and "(operator skip)" in out
    assert "presented 1, skipped 1 (mentor1_robot), failed 0" in out
    events = read_trace(trace)
    assert events[0]["event"] == "header" and events[0]["clock"] == "virtual"
    assert events[0]["tour"] == "Robotics laboratory tour" and events[0]["backend"] == "sim"
    assert events[-1] == {**events[-1], "event": "tour_done", "reason": "completed"}
    ops = [e for e in events if e["event"] == "operator"]
    assert ops and ops[0]["source"] == "script" and ops[0]["result"] == "accepted"


def test_the_same_seed_gives_the_same_tour_trace(tmp_path: Path) -> None:
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    for path in (a, b):
        assert main(["tour", "--fast", "--quiet", *TWO, "--seed", "3", "--trace", str(path)]) == 0
    assert a.read_text() == b.read_text()


def test_robot_lost_exits_non_zero(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "tour",
            "--fast",
            "--quiet",
            *TWO,
            "--fault",
            "robot-lost:30:400",
            "--recover-timeout",
            "5",
        ]
    )
    assert code == 3  # EXIT_ROBOT_LOST, as play's
    assert "summary: tour robot_lost" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--operator", "pause"], "expected 'T COMMAND'"),
        (["--operator", "5 jump"], "unknown command 'jump'"),
        (["--fault", "nav"], "expected nav:ID"),
        (["--fault", "nav:nowhere"], "no exhibit 'nowhere'"),
        (["--exhibits", "nowhere"], "no exhibit 'nowhere'"),
        (["--exhibits", ","], "--exhibits ',' names no exhibit"),
        (["--fast", "--backend", "zenoh"], "--fast (virtual time) works only with --backend sim"),
    ],
)
def test_bad_input_is_a_clear_error(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["tour", "--fast", "--quiet", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize("command", ["tour", "demo"])
@pytest.mark.parametrize(
    "flag", ["--recover-timeout=-1", "--answer-timeout=nan", "--gen-timeout=-3", "--lead=inf"]
)
def test_bad_seconds_are_a_usage_error(
    command: str, flag: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A negative, nan or infinite time was taken as given (a negative recover timeout
    gave up on a lost robot at once), as play's --lead once did."""
    with pytest.raises(SystemExit) as exc:
        main([command, "--fast", "--quiet", flag])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert flag.split("=")[0] in err and "expected seconds >= 0" in err
    assert "Traceback" not in err


def test_a_missing_corpus_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tour", str(tmp_path / "nope"), "--fast"]) == 2
    assert "no such corpus folder or tour file" in capsys.readouterr().err


def test_show_tree_prints_the_behaviour_tree(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tour", "--fast", "--quiet", "--show-tree", "--exhibits", "mentor1_robot"]) == 0
    out = capsys.readouterr().out
    for node in (
        "tour",
        "intro",
        "exhibits in order",
        "safe state",
        "reach the stand (one retry)",
        "navigate",
        "present",
        "wait for the robot",
        "apologise",
        "outro",
    ):
        assert node in out


def test_metrics_on_a_tour_trace_per_exhibit_and_whole(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "tour.jsonl"
    assert main(["tour", "--fast", "--quiet", *TWO, "--trace", str(trace)]) == 0
    capsys.readouterr()
    assert main(["metrics", str(trace), "--json"]) == 0
    (data,) = json.loads(capsys.readouterr().out)["traces"]
    assert data["kind"] == "tour" and data["header"]["schema"] == 2
    assert [x["exhibit"] for x in data["exhibits"]] == [
        "intro",
        "mentor1_robot",
        "soft_gripper",
        "outro",
    ]
    assert data["tour"]["presented"] == 2
    assert isinstance(data["whole"]["total_actions"], int)
    assert data["whole"]["total_actions"] == sum(x["total_actions"] for x in data["exhibits"])
    assert main(["metrics", str(trace)]) == 0
    table = capsys.readouterr().out
    assert "tour completed" in table and "soft_gripper" in table


def test_timeline_folder_has_the_tour_and_each_scenario(tmp_path: Path) -> None:
    folder = tmp_path / "tl"
    assert main(["tour", "--fast", "--quiet", *TWO, "--timeline", str(folder)]) == 0
    index = (folder / "index.html").read_text(encoding="utf-8")
    assert index.count('class="nav"') == 1  # one move: to the soft gripper's stand
    assert index.count('class="visit"') == 2
    assert 'href="03_soft_gripper.html"' in index
    assert (folder / "03_soft_gripper.html").is_file()


def test_offline_generation_presents_generated_scenarios(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert (
        main(["tour", "--fast", "--quiet", "--exhibits", "soft_gripper", "--llm", "offline"]) == 0
    )
    assert "presented 1" in capsys.readouterr().out


def test_the_bundled_tour_with_a_script_and_faults_gives_the_tour_trace(tmp_path: Path) -> None:
    trace = tmp_path / "tour.jsonl"
    args = [
        "tour",
        "--fast",
        "--quiet",
        "--trace",
        str(trace),
        "--operator",
        "5 pause",
        "--operator",
        "9 resume",
        "--operator",
        "150 skip",
        "--operator",
        "260 goto exoskeleton",
        "--operator",
        "300 repeat",
        "--fault",
        "nav-once:quadruped_robot",
        "--fault",
        "nav:surgical_robot_model",
    ]
    assert main(args) == 0
    events = read_trace(trace)
    kinds = {e["event"] for e in events}
    for kind in (
        "header",
        "tour_start",
        "nav_start",
        "nav_progress",
        "nav_done",
        "nav_fail",
        "exhibit_start",
        "exhibit_done",
        "operator",
        "pause",
        "resume",
        "tour_done",
    ):
        assert kind in kinds, kind
    outcomes = {e["outcome"] for e in events if e["event"] == "exhibit_done"}
    assert {"presented", "skipped", "repeated"} <= outcomes
    assert all("exhibit" in e for e in events if e["event"] in ("request", "start", "speech_start"))
