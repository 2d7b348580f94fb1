"""Traces to export: corpus scenarios played in virtual time, and a tour built by hand."""

from __future__ import annotations

import copy
from typing import Any

import pytest

from mentorguide.player import run
from mentorguide.player.session import default_tour
from mentorguide.tour import Tour, bundled_corpus_path
from mentorguide.trace import timed

CONFLICTS = (
    "<anim:right_arm;wave;1> Hello <anim:right_arm;wave;1> there, dear friends. "
    "<exh:mentor1_robot> Here I am, <look:audience> and you are there. "
    "<anim:both_arms;shrug;1> Well <pose:right_arm;raised> who knows. <facial:joy> Fine."
)
"""Ignored (same priority, early), delegated and pre-empted actions in a few seconds."""

SCENARIOS = ("mentor1_robot", "soft_gripper", "3d_printer_lab")


def header(**extra: Any) -> dict[str, Any]:
    return {
        "event": "header",
        "schema": 2,
        "mentorguide": "0.1.0",
        "profile": "mentor1",
        "system": "multiagent",
        "seed": 0,
        "clock": "virtual",
        "tour": "Robotics laboratory tour",
        "backend": "sim",
        **extra,
    }


@pytest.fixture(scope="session")
def tour() -> Tour:
    return default_tour()


@pytest.fixture(scope="session")
def scenario_traces() -> dict[str, list[dict[str, Any]]]:
    """Three corpus scenarios (multi-agent), one baseline run and a conflict scenario."""
    root = bundled_corpus_path()
    traces = {}
    for name in SCENARIOS:
        text = (root / name / "scenario.txt").read_text(encoding="utf-8")
        traces[name] = run(text, seed=1).trace.events
    baseline = (root / "soft_gripper" / "baseline.txt").read_text(encoding="utf-8")
    traces["baseline"] = run(baseline, system="baseline").trace.events
    # a header of this file's own in place of the run's (the tests compare it)
    traces["conflicts"] = [header(), *timed(run(CONFLICTS, seed=2).trace.events)]
    return traces


def tour_trace(exhibits: list[tuple[str, list[dict[str, Any]]]]) -> list[dict[str, Any]]:
    """A SPEC §10 tour trace from scenario traces: header, tour_start, then per exhibit
    nav_start/nav_progress/nav_done, exhibit_start, its events (with ``exhibit``, shifted
    to tour time), exhibit_done; tour_done. Action ids restart at a1 in each exhibit."""
    out: list[dict[str, Any]] = [header(), {"t": 0.0, "event": "tour_start"}]
    t = 0.0
    x, y = 0.0, 0.0
    for n, (exhibit, events) in enumerate(exhibits):
        gx, gy, heading = 1.0 + n, -0.5 * n, 30.0 * (n + 1)
        out.append({"t": t, "event": "nav_start", "exhibit": exhibit, "goal": [gx, gy, heading]})
        out.append({"t": t + 1.0, "event": "nav_progress", "exhibit": exhibit, "progress": 0.5})
        t += 2.0
        out.append({"t": t, "event": "nav_done", "exhibit": exhibit, "pose": [gx, gy, heading]})
        x, y = gx, gy
        out.append({"t": t, "event": "exhibit_start", "exhibit": exhibit})
        last = t
        for e in events:
            if e.get("event") == "header":
                continue
            shifted = copy.deepcopy(e)
            shifted["t"] = round(t + float(e["t"]), 6)
            shifted["exhibit"] = exhibit
            last = shifted["t"]
            out.append(shifted)
        t = last
        out.append({"t": t, "event": "exhibit_done", "exhibit": exhibit, "outcome": "presented"})
    out.append({"t": t + 0.5, "event": "exhibit_start", "exhibit": "nowhere"})
    out.append({"t": t + 0.5, "event": "nav_start", "exhibit": "nowhere", "goal": [x, y + 3, 0]})
    out.append({"t": t + 1.5, "event": "nav_fail", "exhibit": "nowhere", "reason": "blocked"})
    out.append({"t": t + 1.5, "event": "exhibit_done", "exhibit": "nowhere", "outcome": "skipped"})
    out.append({"t": t + 2.0, "event": "tour_done", "reason": "completed"})
    return out


@pytest.fixture(scope="session")
def tour_events(scenario_traces: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    return tour_trace(
        [
            ("mentor1_robot", scenario_traces["mentor1_robot"]),
            ("soft_gripper", scenario_traces["soft_gripper"]),
        ]
    )
