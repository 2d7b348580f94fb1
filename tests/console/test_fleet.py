"""A fleet on loopback: one Zenoh router, three simulated robots, three controllers and one
console that lists all three and pauses one of them — only that one pauses."""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from _support import free_port, spawn, wait_for_line
from mentorguide.trace import read_trace

pytestmark = pytest.mark.zenoh
pytest.importorskip("zenoh")
pytest.importorskip("starlette")

TOKEN = "fleet-token-77"
SHORT = (
    "Hello and welcome to the laboratory. <anim:right_arm;wave;1> I am one of the robot "
    "guides of this room. <facial:joy> Today I will show you around our exhibits. "
    "<look:mentor1_robot> Here you can see my spare head. Please stay close to me."
)


class _Procs:
    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[str]] = []

    def start(self, *args: str, wait_for: str | None = None, timeout: float = 40.0) -> Any:
        proc = spawn(*args, env={"MENTORGUIDE_TOKEN": TOKEN})
        self.procs.append(proc)
        if wait_for is not None:
            wait_for_line(proc, wait_for, timeout)
        return proc

    def stop_all(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in reversed(self.procs):
            try:
                proc.communicate(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()


@pytest.fixture()
def procs() -> Iterator[_Procs]:
    p = _Procs()
    try:
        yield p
    finally:
        p.stop_all()


def test_one_console_pauses_one_robot_of_three(tmp_path: Path, procs: _Procs) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    procs.start("router", "--listen", endpoint, wait_for="ready:")
    robots = ("r1", "r2", "r3")
    started = [procs.start("sim-robot", "--connect", endpoint, "--id", r) for r in robots]
    for proc in started:  # the three start at once, each awaited
        wait_for_line(proc, "ready:", 40.0)
    port = free_port()
    procs.start("console", "--zenoh", endpoint, "--console", str(port), wait_for="console:")
    url = f"http://127.0.0.1:{port}/"
    auth = {"Authorization": f"Bearer {TOKEN}"}

    def robots_seen() -> dict[str, Any]:
        return httpx.get(url + "api/state", headers=auth, timeout=10).json()["robots"]

    deadline = time.monotonic() + 20
    while set(robots_seen()) != set(robots) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert set(robots_seen()) == set(robots)  # from their liveliness tokens alone

    scenario = tmp_path / "short.txt"
    scenario.write_text(SHORT, encoding="utf-8")
    controllers = {
        r: procs.start(
            "play",
            str(scenario),
            "--quiet",
            "--backend",
            "zenoh",
            "--zenoh-endpoint",
            endpoint,
            "--robot",
            r,
            "--trace",
            str(tmp_path / f"{r}.jsonl"),
        )
        for r in robots
    }
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        seen = robots_seen()
        if all(seen[r]["sentence"]["word"] for r in robots):
            break
        time.sleep(0.2)
    else:
        raise AssertionError(f"not every robot speaks: {seen}")
    pause = httpx.post(
        url + "api/command", json={"robot": "r2", "command": "pause"}, headers=auth, timeout=20
    )
    assert pause.status_code == 200, pause.text
    deadline = time.monotonic() + 20
    while not robots_seen()["r2"]["paused"] and time.monotonic() < deadline:
        time.sleep(0.2)
    seen = robots_seen()
    assert seen["r2"]["paused"] and not seen["r1"]["paused"] and not seen["r3"]["paused"]
    for r in ("r1", "r3"):  # the others play to their end
        assert controllers[r].wait(timeout=60) == 0
    assert controllers["r2"].poll() is None  # still paused
    resume = httpx.post(
        url + "api/command", json={"robot": "r2", "command": "resume"}, headers=auth, timeout=20
    )
    assert resume.status_code == 200, resume.text
    assert controllers["r2"].wait(timeout=60) == 0
    for r in robots:
        events = read_trace(tmp_path / f"{r}.jsonl")
        ops = [(e["command"], e["source"]) for e in events if e["event"] == "operator"]
        assert ops == ([("pause", "console"), ("resume", "console")] if r == "r2" else []), r
        assert events[-1]["event"] == "done"


def test_a_console_that_joins_a_tour_late_gets_its_history(tmp_path: Path, procs: _Procs) -> None:
    """Session 3: tour controllers did not answer ``history`` (play did): a console that
    joined mid-tour had no header and nothing of the exhibit under way."""
    import json

    from mentorguide.backends.zenoh import _get_one, import_zenoh, zenoh_config

    from ..guide.conftest import short_corpus

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    procs.start("router", "--listen", endpoint, wait_for="ready:")
    procs.start("sim-robot", "--connect", endpoint, "--id", "r1", wait_for="ready:")
    corpus = short_corpus(tmp_path)
    tour = procs.start(
        *("tour", str(corpus), "--backend", "zenoh", "--zenoh-endpoint", endpoint),
        *("--robot", "r1", "--quiet", "--trace", str(tmp_path / "tour.jsonl")),
        wait_for="mentorguide tour:",
    )
    zenoh = import_zenoh()
    session = zenoh.open(zenoh_config(mode="client", connect=[endpoint]))
    try:
        deadline = time.monotonic() + 30
        events: list[dict[str, Any]] = []
        while time.monotonic() < deadline:  # until the tour is at its first exhibit
            raw = _get_one(session, "mentorguide/r1/history", None, 2.0)
            events = json.loads(raw)["events"] if raw else []
            if any(e.get("event") == "exhibit_start" for e in events):
                break
            time.sleep(0.3)
    finally:
        session.close()
    assert events and events[0]["event"] == "header" and events[0]["tour"] == "Short test tour"
    assert events[1]["event"] == "exhibit_start" and events[1]["exhibit"] == "first"
    assert [e["t"] for e in events[1:]] == sorted(e["t"] for e in events[1:])
    port = free_port()  # a console now: the exhibit under way, from the history
    procs.start("console", "--zenoh", endpoint, "--console", str(port), wait_for="console:")
    auth = {"Authorization": f"Bearer {TOKEN}"}
    deadline = time.monotonic() + 20
    state: dict[str, Any] = {}
    while time.monotonic() < deadline:
        robots = httpx.get(f"http://127.0.0.1:{port}/api/state", headers=auth, timeout=10)
        state = robots.json()["robots"].get("r1", {})
        if state.get("header"):
            break
        time.sleep(0.2)
    assert state["header"]["tour"] == "Short test tour"
    assert tour.wait(timeout=60) == 0


def test_a_late_history_goes_before_the_live_events_that_overtook_it() -> None:
    from mentorguide.console.fleet import trace_history
    from mentorguide.console.server import RobotFeed

    header = {"event": "header", "tour": "T"}
    trace = [
        header,
        {"t": 0.0, "event": "tour_start"},
        {"t": 1.0, "event": "exhibit_start", "exhibit": "a"},
        {"t": 5.0, "event": "exhibit_done", "exhibit": "a"},
        {"t": 5.0, "event": "exhibit_start", "exhibit": "b"},
        {"t": 6.0, "event": "speech_start", "exhibit": "b"},
        {"t": 7.0, "event": "speech_end", "exhibit": "b"},
    ]
    history = trace_history(trace)
    assert history == [header, *trace[4:]]  # since the current exhibit started
    assert trace_history(trace[:2]) == trace[:2]  # before the first exhibit: everything
    feed = RobotFeed(robot="r1")
    feed.publish(trace[6])  # live, before the history came
    feed.backfill(history[0], history[1:])
    assert feed.header == header
    assert feed.events == trace[4:]
    assert feed.history() == history
