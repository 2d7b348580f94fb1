"""A real two-process tour over Zenoh (``sim-robot --zenoh`` + ``tour --backend zenoh``),
in real time, steered by operator commands on ``mentorguide/<robot>/operator``."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip(
    "zenoh", reason="eclipse-zenoh is not installed (pip install 'mentorguide[zenoh]')"
)

from _support import finish, wait_for_line, zenoh_endpoint
from mentorguide.backends.zenoh import import_zenoh, zenoh_config
from mentorguide.trace import read_trace

from ..backends.conftest import RobotProcess, sim_robot_process  # noqa: F401
from .conftest import short_corpus, start_tour_over_zenoh

pytestmark = pytest.mark.zenoh


def test_a_two_process_tour_over_zenoh_with_operator_commands(
    tmp_path: Path,
    sim_robot_process: Callable[..., RobotProcess],  # noqa: F811
) -> None:
    endpoint = zenoh_endpoint()
    sim_robot_process("--zenoh", endpoint)
    corpus = short_corpus(tmp_path)
    trace = tmp_path / "tour.jsonl"
    zenoh = import_zenoh()
    session = zenoh.open(zenoh_config(mode="client", connect=[endpoint]))
    results: list[dict[str, Any]] = []
    paused = threading.Event()

    def on_trace(sample: Any) -> None:
        if json.loads(sample.payload.to_bytes()).get("event") == "pause":
            paused.set()

    subs = [
        session.declare_subscriber(
            "mentorguide/mentor_1/operator/result",
            lambda s: results.append(json.loads(s.payload.to_bytes())),
        ),
        session.declare_subscriber("mentorguide/mentor_1/trace", on_trace),
    ]
    proc = start_tour_over_zenoh(corpus, endpoint, trace)
    try:
        wait_for_line(proc, "mentorguide tour:", 40)
        time.sleep(0.5)
        key = "mentorguide/mentor_1/operator"
        session.put(key, json.dumps({"command": "resume"}).encode())  # not paused
        session.put(key, b"not json")
        time.sleep(0.3)
        session.put(key, json.dumps({"command": "pause"}).encode())
        assert paused.wait(30), "the tour never paused"  # at its sentence end
        time.sleep(0.5)  # paused for a while
        session.put(key, json.dumps({"command": "resume"}).encode())
        out, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for sub in subs:
            sub.undeclare()
        session.close()
    assert proc.returncode == 0, err
    assert "summary: tour completed" in out
    events = read_trace(trace)
    assert events[0]["event"] == "header" and events[0]["backend"] == "zenoh"
    outcomes = [(e["exhibit"], e["outcome"]) for e in events if e["event"] == "exhibit_done"]
    assert outcomes == [("first", "presented"), ("second", "presented")]
    (nav_start,) = [e for e in events if e["event"] == "nav_start"]
    (nav_done,) = [e for e in events if e["event"] == "nav_done"]
    assert nav_start["exhibit"] == "second" and nav_done["pose"] == pytest.approx([1.0, 0.0, 0.0])
    assert 0.9 <= nav_done["duration"] <= 3.0  # 1 m at 1 m/s plus two quarter turns... none here
    ops = [(e["command"], e["source"], e["result"]) for e in events if e["event"] == "operator"]
    assert ops == [
        ("resume", "zenoh", "not_paused"),
        ("pause", "zenoh", "accepted"),
        ("resume", "zenoh", "accepted"),
    ]
    assert [e["event"] for e in events if e["event"] in ("pause", "resume")] == ["pause", "resume"]
    codes = [r["result"] for r in results]
    assert "invalid" in codes and codes.count("accepted") == 2 and "not_paused" in codes


def _cut_move_checks(events: list[dict[str, Any]], robot_base: list[float]) -> None:
    """A skip cut the move to ``second``: the controller's pose after it is where the robot
    reports its base, and ``third`` (no stand) is presented from there."""
    (cut,) = [e for e in events if e["event"] == "nav_fail"]
    assert (cut["exhibit"], cut["reason"], cut["by"]) == ("second", "cancelled", "skip")
    assert 0.05 < cut["pose"][0] < 0.95, cut  # halted on the way
    assert cut["pose"] == pytest.approx(robot_base, abs=1e-3)
    third = next(e for e in events if e["event"] == "exhibit_start" and e["exhibit"] == "third")
    assert third["pose"] == cut["pose"]
    assert events[-1]["event"] == "tour_done" and events[-1]["pose"] == cut["pose"]
    outcomes = [(e["exhibit"], e["outcome"]) for e in events if e["event"] == "exhibit_done"]
    assert outcomes == [("first", "presented"), ("second", "skipped"), ("third", "presented")]


def test_a_cut_move_over_zenoh_reads_the_robots_pose_back(
    tmp_path: Path,
    sim_robot_process: Callable[..., RobotProcess],  # noqa: F811
) -> None:
    """Session 3: after a cancelled move the next bearings came from the pose before it."""
    from mentorguide.backends.zenoh import _get_one

    endpoint = zenoh_endpoint()
    sim_robot_process("--zenoh", endpoint)
    corpus = short_corpus(tmp_path, third=True, base_speed=0.2)  # 1 m in 5 s from ~7 s
    trace = tmp_path / "tour.jsonl"
    proc = start_tour_over_zenoh(corpus, endpoint, trace, "--operator", "9.8 skip")
    _, err = finish(proc, 90)
    assert proc.returncode == 0, err
    zenoh = import_zenoh()
    session = zenoh.open(zenoh_config(mode="client", connect=[endpoint]))
    try:
        state = _get_one(session, "mentorguide/mentor_1/state", None, 5.0)
    finally:
        session.close()
    assert state is not None
    _cut_move_checks(read_trace(trace), json.loads(state)["state"]["base"])
