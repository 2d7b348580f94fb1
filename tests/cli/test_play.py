"""``mentorguide play`` and ``mentorguide demo`` from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mentorguide
from mentorguide.cli import main


def test_play_fast_writes_a_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "s.txt"
    src.write_text("Hello <anim:right_arm;wave;1> there. <facial:joy> Welcome!", encoding="utf-8")
    out = tmp_path / "t.jsonl"
    assert main(["play", str(src), "--fast", "--trace", str(out)]) == 0
    text = capsys.readouterr().out
    assert "summary" in text and "interrupted" in text and str(out) in text
    events = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
    assert events[0]["event"] == "header" and events[-1]["event"] == "done"
    assert events[1]["event"] == "speech_start"
    assert events[0] == {
        "event": "header",
        "schema": 2,
        "mentorguide": mentorguide.__version__,
        "profile": "MENTOR-1",
        "system": "multiagent",
        "seed": 0,
        "clock": "virtual",
        "tour": "Robotics laboratory tour",
        "backend": "sim",
    }


def test_play_refuses_errors_unless_repair(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "bad.txt"
    src.write_text(
        "Hello <facial:zzzzzzqq> there <anim:right_hand;wave;1> friend.", encoding="utf-8"
    )
    assert main(["play", str(src), "--fast"]) == 1
    err = capsys.readouterr().err
    assert "refusing" in err and "--repair" in err and "bad.txt:1:" in err
    assert main(["play", str(src), "--fast", "--repair"]) == 0
    out = capsys.readouterr().out
    assert "dropped" in out and "repaired" in out and "summary" in out


def test_play_real_time_prints_plain_live_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "s.txt"
    src.write_text("<facial:joy> Hi.", encoding="utf-8")
    assert main(["play", str(src)]) == 0
    out = capsys.readouterr().out
    assert "“Hi.”" in out and "facial:joy" in out and "summary" in out


def test_play_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["play", str(tmp_path / "nope.txt"), "--fast"]) == 2
    assert "no such file" in capsys.readouterr().err


def test_demo_fast(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--fast", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for word in ("summary", "ignored", "delayed", "total", "presented 3", str(tmp_path)):
        assert word in out
    assert [p.name for p in sorted(tmp_path.glob("*.jsonl"))] == ["tour.jsonl"]
    pages = sorted(p.name for p in (tmp_path / "timeline").glob("*.html"))
    assert pages == [
        "01_intro.html",
        "02_mentor1_robot.html",
        "03_soft_gripper.html",
        "04_3d_printer_lab.html",
        "05_outro.html",
        "index.html",
    ]


def test_demo_refuses_an_unknown_exhibit(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["demo", "--fast", "--exhibits", "nonesuch", "--out", str(tmp_path)]) == 2
    assert "nonesuch" in capsys.readouterr().err


def test_play_baseline_with_lead(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mentorguide.player import available_systems

    if "baseline" not in available_systems():
        pytest.skip("baseline controller not built")
    src = tmp_path / "s.txt"
    src.write_text(
        "<facial:joy> Hello there, <anim:right_arm;wave;1> my dear friends.", encoding="utf-8"
    )
    out = tmp_path / "t.jsonl"
    args = [
        "play",
        str(src),
        "--fast",
        "--system",
        "baseline",
        "--lead",
        "0.3",
        "--trace",
        str(out),
    ]
    assert main(args) == 0
    events = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
    wave = next(
        e for e in events if e["event"] == "request" and e.get("action", "").startswith("anim")
    )
    assert wave["t"] == pytest.approx(wave["planned_t"] - 0.3, abs=1e-6)


def test_play_writes_a_timeline_picture(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "s.txt"
    src.write_text("Hello <anim:right_arm;wave;1> there. <facial:joy> Welcome!", encoding="utf-8")
    page = tmp_path / "timeline.html"
    assert main(["play", str(src), "--fast", "--timeline", str(page)]) == 0
    assert str(page) in capsys.readouterr().out
    html = page.read_text(encoding="utf-8")
    assert "<svg" in html and "anim:right_arm;wave;1" in html and "Welcome" in html
    assert "<script src=" not in html and "https://" not in html


def test_play_missing_file_says_what_to_give(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["play", str(tmp_path / "nope.txt"), "--fast"]) == 2
    err = capsys.readouterr().err
    assert "nope.txt" in err and "'-' to read stdin" in err


@pytest.mark.parametrize("lead", ["-1", "nan", "inf", "soon"])
def test_play_rejects_a_bad_lead_as_a_usage_error(
    lead: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "s.txt"
    src.write_text("Hello <anim:right_arm;wave;1> there.", encoding="utf-8")
    with pytest.raises(SystemExit) as exc:
        main(["play", str(src), "--fast", f"--lead={lead}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--lead" in err and ">= 0" in err and "Traceback" not in err


@pytest.mark.parametrize("command", ["play", "demo"])
@pytest.mark.parametrize("backend", ["zenoh", "ros"])
def test_fast_with_a_remote_backend_is_refused(
    command: str, backend: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "s.txt"
    src.write_text("Hello <anim:right_arm;wave;1> there.", encoding="utf-8")
    target = [str(src)] if command == "play" else ["--out", str(tmp_path)]
    assert main([command, *target, "--fast", "--backend", backend]) == 2
    err = capsys.readouterr().err
    assert "--fast (virtual time) works only with --backend sim" in err
    assert "drop --fast" in err


def test_play_a_binary_file_is_an_error_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "b.txt"
    path.write_bytes(b"Hello \xf0\x28\x8c\x28 there.")
    assert main(["play", str(path), "--fast"]) == 2
    assert f"{path}: not UTF-8 text" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--trace", "--timeline"])
def test_play_output_to_a_folder_is_refused_before_the_run(
    flag: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "s.txt"
    src.write_text("Hello <anim:right_arm;wave;1> there.", encoding="utf-8")
    assert main(["play", str(src), "--fast", flag, str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert f"{flag} {tmp_path}: is a folder" in err and "summary" not in out


def test_play_same_instant_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "s.txt"
    src.write_text("<pose:right_arm;raised> <anim:right_arm;wave;1> Hello there.", encoding="utf-8")
    reasons: dict[str, list[str]] = {}
    for mode in ("together", "sequential"):
        out = tmp_path / f"{mode}.jsonl"
        assert main(["play", str(src), "--fast", "--same-instant", mode, "--trace", str(out)]) == 0
        events = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
        pose = [e for e in events if e.get("action") == "pose:right_arm;raised"]
        reasons[mode] = [e.get("reason") or e["event"] for e in pose[1:]]
    capsys.readouterr()
    assert reasons["together"] == ["same_instant"]
    assert reasons["sequential"] == ["start", "cancel"]
