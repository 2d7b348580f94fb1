"""The console's HTTP and WebSocket API against a real ``play --console`` process."""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from _support import spawn
from mentorguide.cli import main
from mentorguide.trace import read_trace

from .conftest import SCENARIO, free_port

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

TOKEN = "test-token-5f3a"


@dataclass
class LiveRun:
    proc: subprocess.Popen[str]
    url: str
    trace: Path
    first_line: str

    def post(self, body: dict[str, object], token: str | None = TOKEN) -> httpx.Response:
        headers = {"Authorization": f"Bearer {token}"} if token is not None else {}
        return httpx.post(self.url + "api/command", json=body, headers=headers, timeout=20)


def start_play(tmp_path: Path, *extra: str, scale: str = "4") -> LiveRun:
    port = free_port()
    trace = tmp_path / "live.jsonl"
    proc = spawn(
        "play", str(SCENARIO), "--quiet", "--time-scale", scale, "--console", str(port),
        "--trace", str(trace), *extra, env={"MENTORGUIDE_TOKEN": TOKEN},
    )  # fmt: skip
    assert proc.stdout is not None
    first = proc.stdout.readline()
    assert first.startswith("console: "), first + (proc.stderr.read() if proc.stderr else "")
    return LiveRun(proc, f"http://127.0.0.1:{port}/", trace, first)


@pytest.fixture()
def live(tmp_path: Path) -> Iterator[LiveRun]:
    run = start_play(tmp_path)
    try:
        yield run
    finally:
        if run.proc.poll() is None:
            run.proc.terminate()
        run.proc.communicate(timeout=30)


def test_a_given_token_is_not_printed(live: LiveRun) -> None:
    assert TOKEN not in live.first_line
    assert "?token=…" in live.first_line


def test_state_and_commands_need_the_token(live: LiveRun) -> None:
    assert httpx.get(live.url + "api/state").status_code == 401
    assert (
        httpx.get(live.url + "api/state", headers={"Authorization": "Bearer nope"}).status_code
        == 401
    )
    assert live.post({"command": "preempt"}, token=None).status_code == 401
    wrong = live.post({"command": "preempt"}, token="nope")
    assert wrong.status_code == 401
    assert TOKEN not in wrong.text and "nope" not in wrong.text
    page = httpx.get(live.url)  # the page itself holds no data: it asks for the token
    assert page.status_code == 200 and "console.js" in page.text
    state = httpx.get(live.url + "api/state", headers={"Authorization": f"Bearer {TOKEN}"})
    assert state.status_code == 200
    robots = state.json()["robots"]
    assert list(robots) == ["mentor_1"]
    assert robots["mentor_1"]["header"]["event"] == "header"


def test_a_command_that_does_not_apply_now_is_409_and_not_recorded(live: LiveRun) -> None:
    resume = live.post({"command": "resume"})
    assert resume.status_code == 409
    assert "not_paused" in resume.json()["error"]
    assert live.post({"command": "goto", "exhibit": "soft_gripper"}).status_code == 409
    assert live.post({"command": "dance"}).status_code == 400
    assert live.post({"command": "preempt", "robot": "nobody"}).status_code == 404
    ok = live.post({"command": "preempt"})
    assert ok.status_code == 200, ok.text
    assert ok.json()["event"]["source"] == "console"
    live.proc.communicate(timeout=30)  # the only scenario was cut: play ends
    events = read_trace(live.trace)
    operators = [e for e in events if e["event"] == "operator"]
    assert [(e["command"], e["source"], e["result"]) for e in operators] == [
        ("preempt", "console", "accepted")
    ]
    done = events[-1]
    assert done["event"] == "done" and done["reason"] == "preempt"
    assert done["t"] < 30.0  # cut short: the scenario is ~93 s


def test_the_stream_starts_with_the_header_then_history_then_live(live: LiveRun) -> None:
    from websockets.sync.client import connect

    time.sleep(1.0)  # some history first
    ws_url = live.url.replace("http", "ws") + f"api/events?token={TOKEN}"
    # close_timeout: the server answers a client's close only when it next sends (it never
    # reads the socket), up to 10 s later in a quiet stretch; what is asserted is the stream
    with connect(ws_url, open_timeout=10, close_timeout=1) as ws:
        first = json.loads(ws.recv(timeout=10))
        assert first["event"] == "header" and first["schema"] == 2 and first["robot"] == "mentor_1"
        assert "t" not in first
        second = json.loads(ws.recv(timeout=10))
        assert second["event"] == "speech_start" and second["t"] < 0.1  # history from the start
        seen = []
        while len(seen) < 2000:  # live events keep coming after the history
            seen.append(json.loads(ws.recv(timeout=20)))
            if seen[-1].get("t", 0.0) > 2.0:
                break
        assert all(e["robot"] == "mentor_1" for e in seen)
        assert seen[-1]["t"] > 2.0


def test_a_wrong_token_gets_nothing_from_the_stream(live: LiveRun) -> None:
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    for query in ("?token=wrong", ""):
        with (
            pytest.raises(InvalidStatus) as refused,
            connect(live.url.replace("http", "ws") + "api/events" + query, open_timeout=10) as ws,
        ):
            ws.recv(timeout=2)
        assert refused.value.response.status_code == 403


def test_a_random_token_is_printed_once_with_the_url(tmp_path: Path) -> None:
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k != "MENTORGUIDE_TOKEN"}
    proc = spawn(
        "play", str(SCENARIO), "--quiet", "--time-scale", "20", "--console", str(port),
        env=env, inherit_env=False,
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith(f"console: http://127.0.0.1:{port}/?token=")
        token = line.strip().rsplit("=", 1)[1]
        assert len(token) >= 24
        r = httpx.get(f"http://127.0.0.1:{port}/api/state", params={"token": token})
        assert r.status_code == 200
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=30)
    assert token not in out + err  # printed once, never again


def test_a_non_loopback_console_needs_allow_remote(capsys: pytest.CaptureFixture[str]) -> None:
    # in process: refused while the arguments are checked, before anything listens
    argv = ["play", str(SCENARIO), "--fast", "--quiet", "--console", "0.0.0.0:0"]
    assert main(argv) == 2
    assert "--allow-remote" in capsys.readouterr().err


def test_time_scale_refuses_fast_and_real_audio(capsys: pytest.CaptureFixture[str]) -> None:
    for extra in (["--fast"], ["--speech", "espeak"]):
        assert main(["play", str(SCENARIO), "--quiet", "--time-scale", "4", *extra]) == 2
        assert "--time-scale" in capsys.readouterr().err


def test_pause_then_resume_from_the_console(live: LiveRun) -> None:
    time.sleep(0.5)
    pause = live.post({"command": "pause"})
    assert pause.status_code == 200, pause.text
    assert live.post({"command": "pause"}).status_code == 409  # already paused
    deadline = time.monotonic() + 20
    state: dict[str, object] = {}
    while time.monotonic() < deadline:
        state = httpx.get(
            live.url + "api/state", headers={"Authorization": f"Bearer {TOKEN}"}
        ).json()["robots"]["mentor_1"]
        if state["paused"] and not state["speaking"]:
            break
        time.sleep(0.1)
    assert state["paused"]
    resume = live.post({"command": "resume"})
    assert resume.status_code == 200, resume.text
    assert live.post({"command": "preempt"}).status_code == 200
    live.proc.communicate(timeout=30)
    ops = [e for e in read_trace(live.trace) if e["event"] == "operator"]
    assert [(e["command"], e["source"]) for e in ops] == [
        ("pause", "console"),
        ("resume", "console"),
        ("preempt", "console"),
    ]


def test_a_tour_takes_the_console_commands_through_its_channel(tmp_path: Path) -> None:
    port = free_port()
    trace = tmp_path / "tour.jsonl"
    proc = spawn(
        "tour", "--quiet", "--time-scale", "8", "--exhibits", "mentor1_robot,soft_gripper",
        "--console", str(port), "--trace", str(trace), env={"MENTORGUIDE_TOKEN": TOKEN},
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        line = ""
        while not line.startswith("console: "):
            line = proc.stdout.readline()
            assert line, proc.stderr.read() if proc.stderr else ""
        url = f"http://127.0.0.1:{port}/"
        auth = {"Authorization": f"Bearer {TOKEN}"}

        def post(body: dict[str, object]) -> httpx.Response:
            return httpx.post(url + "api/command", json=body, headers=auth, timeout=20)

        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            state = httpx.get(url + "api/state", headers=auth).json()["robots"]["mentor_1"]
            if state["tour"]["current"] == "mentor1_robot":
                break
            time.sleep(0.1)
        assert [e["id"] for e in state["tour"]["exhibits"]] == ["mentor1_robot", "soft_gripper"]
        assert post({"command": "resume"}).status_code == 409  # not paused
        assert post({"command": "goto", "exhibit": "nowhere"}).status_code == 409
        skip = post({"command": "skip"})
        assert skip.status_code == 200, skip.text
        assert post({"command": "stop"}).status_code == 200
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.communicate(timeout=30)
    events = read_trace(trace)
    ops = [(e["verb"], e["source"], e["result"]) for e in events if e["event"] == "operator"]
    assert ("skip", "console", "accepted") in ops and ("stop", "console", "accepted") in ops
    done = [e for e in events if e["event"] == "exhibit_done"]
    assert done[0]["exhibit"] == "mentor1_robot" and done[0]["outcome"] == "skipped"


def test_replay_serves_its_audio_to_the_token_only(tmp_path: Path, trace_file: Path) -> None:
    import wave

    wav = tmp_path / "speech.wav"
    with wave.open(str(wav), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(22050)
        w.writeframes(b"\0\0" * 2205)
    port = free_port()
    proc = spawn(
        "replay", str(trace_file), "--wav", str(wav), "--console", str(port),
        env={"MENTORGUIDE_TOKEN": TOKEN},
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().startswith("mentorguide replay:")
        assert proc.stdout.readline().startswith("console: ")
        url = f"http://127.0.0.1:{port}/"
        assert httpx.get(url + "api/audio").status_code == 401
        audio = httpx.get(url + "api/audio", params={"token": TOKEN})
        assert audio.status_code == 200 and audio.content == wav.read_bytes()
        info = httpx.get(url + "api/info", params={"token": TOKEN}).json()
        assert info["mode"] == "replay" and info["audio"] is True
        at = httpx.get(url + "api/state", params={"token": TOKEN, "t": "16.0"}).json()
        assert at["robots"]["replay"]["t"] == 16.0
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
