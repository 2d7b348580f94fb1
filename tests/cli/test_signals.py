"""SIGTERM to ``play`` and ``demo`` is handled like Ctrl-C (SPEC §12), with real processes:
preempt, safe state, the trace flushed and closed, exit 143."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

from _support import finish
from _support import jsonl as _events
from _support import spawn as _start
from _support import wait_for_line as _wait_for_line
from mentorguide.control import check_trace
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path


def _terminate(proc: subprocess.Popen[str], after: float) -> tuple[str, float]:
    time.sleep(after)
    proc.send_signal(signal.SIGTERM)
    t0 = time.monotonic()
    _, err = finish(proc, 20)
    return err, time.monotonic() - t0


def test_sigterm_to_play_preempts_to_the_safe_state_and_writes_the_trace(tmp_path: Path) -> None:
    """Issue 10: SIGTERM exited at once, with no trace and no safe pose."""
    scenario = bundled_corpus_path() / "soft_gripper" / "scenario.txt"
    out = tmp_path / "run.jsonl"
    proc = _start("play", str(scenario), "--quiet", "--trace", str(out))
    _wait_for_line(proc, "▶")
    err, took = _terminate(proc, after=3.0)
    assert proc.returncode == 143, err
    assert "terminated (SIGTERM)" in err and str(out) in err
    assert took < 10.0
    events = _events(out)
    assert events[-1]["event"] == "done" and events[-1]["reason"] == "preempt"
    assert 2.0 < float(events[-1]["t"]) < 15.0  # cut short, not played to its end (~60 s)
    stops = {e["action"] for e in events if e.get("source") == "stop" and e["event"] == "start"}
    assert "pose:right_arm;neutral" in stops and "pose:left_arm;neutral" in stops
    assert check_trace(events, load_profile("mentor1")) == []  # I6: every limb sent safe


def test_a_demo_terminated_mid_run_keeps_the_trace_of_what_it_played(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    proc = _start("demo", "--quiet", "--out", str(out))
    _wait_for_line(proc, "mentorguide demo:")
    err, took = _terminate(proc, after=6.0)
    assert proc.returncode == 143, err
    assert "terminated (SIGTERM)" in err and "tour.jsonl" in err
    assert took < 10.0
    events = _events(out / "tour.jsonl")
    assert any(e["event"] == "speech_start" for e in events)  # what it played is kept
    cut = [e for e in events if e["event"] == "done"][-1]
    assert cut["reason"] == "preempt"
    stops = [e for e in events if e.get("source") == "stop" and e["event"] == "complete"]
    assert stops and all(float(e["t"]) <= float(cut["t"]) for e in stops)
    assert events[-1]["event"] == "tour_done"


def test_sigterm_while_the_tour_waits_for_a_lost_robot_says_no_safe_pose_was_sent(
    tmp_path: Path,
) -> None:
    """Session 3: it printed "limbs sent to the safe pose", which a lost robot cannot be."""
    from tests.guide.conftest import short_corpus

    corpus = short_corpus(tmp_path)
    out = tmp_path / "tour.jsonl"
    proc = _start(
        *("tour", str(corpus), "--quiet", "--trace", str(out)),
        *("--fault", "robot-lost:3:60", "--recover-timeout", "60"),
    )
    _wait_for_line(proc, "mentorguide tour:")
    err, took = _terminate(proc, after=6.5)  # lost at 3 s, waiting for it to come back
    assert took < 10.0
    assert proc.returncode == 143, err
    assert "terminated (SIGTERM)" in err and f"trace written to {out}" in err
    assert "limbs sent to the safe pose" not in err
    assert "no safe pose could be sent" in err and "robot is lost" in err
    events = _events(out)
    assert [e.get("reason") for e in events if e["event"] == "done"][-1] == "robot_lost"
    assert events[-1]["event"] == "tour_done" and events[-1]["reason"] == "interrupted"


@pytest.mark.parametrize("command", ["play", "tour"])
def test_ctrl_c_names_the_trace_it_wrote(tmp_path: Path, command: str) -> None:
    """Session 3: Ctrl-C printed only "interrupted", not where the trace went."""
    from tests.guide.conftest import short_corpus

    out = tmp_path / "run.jsonl"
    if command == "play":
        source, ready = bundled_corpus_path() / "soft_gripper" / "scenario.txt", "▶"
    else:
        source, ready = short_corpus(tmp_path), "mentorguide tour:"
    proc = _start(command, str(source), "--quiet", "--trace", str(out))
    _wait_for_line(proc, ready)
    time.sleep(2.5 if command == "play" else 4.0)  # (the tour: in its first exhibit)
    proc.send_signal(signal.SIGINT)
    _, err = finish(proc, 20)
    assert proc.returncode == 130, err
    assert f"mentorguide {command}: interrupted (Ctrl-C)" in err
    assert f"trace written to {out}" in err and "limbs sent to the safe pose" in err
    events = _events(out)
    assert events[-1]["event"] == ("done" if command == "play" else "tour_done")
    cut = [e for e in events if e["event"] == "done"][-1]
    assert cut["reason"] == "preempt"
    stops = {e["action"] for e in events if e.get("source") == "stop" and e["event"] == "start"}
    assert "pose:right_arm;neutral" in stops and "pose:left_arm;neutral" in stops
