"""``--foxglove``: a Foxglove WebSocket client sees the channels and the run, live."""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from _support import free_port
from mentorguide.export.channels import FIXED_TOPICS, SCHEMAS
from mentorguide.export.live import FoxgloveLive
from mentorguide.export.mcap_file import channel_messages
from mentorguide.export.model import room_from_tour
from mentorguide.player import run
from mentorguide.profile import load_profile
from mentorguide.tour import Tour
from mentorguide.trace import Trace

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
"""foxglove-sdk speaks the Foxglove WebSocket protocol under its current name,
``foxglove.sdk.v1`` (the same protocol as ``foxglove.websocket.v1``); a client offers both."""

TEXT = "Hello <anim:right_arm;wave;1> there, <exh:mentor1_robot> dear friends. <facial:joy> Good."


class Client:
    """A Foxglove WebSocket client in a thread: subscribes to every advertised channel and
    counts the messages per topic until ``stop`` or a ``done`` event."""

    def __init__(self, url: str, *, wait_for_server: float = 0.0, until_done: bool = True) -> None:
        self.url = url
        self.wait_for_server = wait_for_server
        self.until_done = until_done
        self.subprotocol: str | None = None
        self.server_info: dict[str, Any] = {}
        self.channels: dict[int, dict[str, Any]] = {}
        self.by_topic: Counter[str] = Counter()
        self.events: list[dict[str, Any]] = []
        self.log_times: list[int] = []
        self.probes = 0
        self.subscribed = threading.Event()
        self.finished = threading.Event()
        self.stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._main, daemon=True)

    def start(self) -> Client:
        self._thread.start()
        return self

    def join(self, timeout: float = 20.0) -> None:
        self._thread.join(timeout)
        assert not self._thread.is_alive(), "client did not finish"
        if self.error is not None:
            raise self.error

    def _main(self) -> None:
        try:
            asyncio.run(self._run())
        except BaseException as exc:  # reported by join()
            self.error = exc
        finally:
            self.finished.set()

    async def _connect(self) -> Any:
        deadline = time.monotonic() + self.wait_for_server
        while True:
            try:
                return await websockets.connect(self.url, subprotocols=SUBPROTOCOLS)
            except OSError:
                if time.monotonic() > deadline:
                    raise
                await asyncio.sleep(0.1)

    async def _run(self) -> None:
        ws = await self._connect()
        subs: dict[int, str] = {}
        try:
            self.subprotocol = ws.subprotocol
            limit = time.monotonic() + 30
            while time.monotonic() < limit and not self.stop.is_set():
                try:
                    raw = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return
                if isinstance(raw, str):
                    msg = json.loads(raw)
                    if msg["op"] == "serverInfo":
                        self.server_info = msg
                    elif msg["op"] == "advertise":
                        new = []
                        for ch in msg["channels"]:
                            self.channels[ch["id"]] = ch
                            sid = len(subs) + 1
                            subs[sid] = ch["topic"]
                            new.append({"id": sid, "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                        if {c["topic"] for c in self.channels.values()} >= set(FIXED_TOPICS):
                            self.subscribed.set()
                    continue
                if raw[0] != 0x01:  # message data: opcode, subscription id, log time, payload
                    continue
                sid, log_time = struct.unpack_from("<IQ", raw, 1)
                topic = subs[sid]
                if topic == "/mentorguide/events":
                    event = json.loads(raw[13:])
                    if event.get("probe"):  # see _until_subscribed: not part of the run
                        self.probes += 1
                        continue
                    self.by_topic[topic] += 1
                    self.events.append(event)
                    self.log_times.append(log_time)
                    if self.until_done and event["event"] == "done":
                        return
                else:
                    self.by_topic[topic] += 1
        finally:
            await ws.close()


def _until_subscribed(live: FoxgloveLive, client: Client) -> None:
    """Probe events until the client gets one (the server applied the subscription)."""
    deadline = time.monotonic() + 10
    while not client.probes:
        assert time.monotonic() < deadline, "subscription never applied"
        live.on_event({"event": "header", "probe": True})
        time.sleep(0.05)
    live.sent = 0  # the client does not count probes


def test_a_client_sees_the_channels_and_every_message(tour: Tour) -> None:
    profile = load_profile("mentor1")
    agents = tuple(a.name for a in profile.agents)
    with FoxgloveLive(port=0, room=room_from_tour(tour), agents=agents) as live:
        assert live.url.startswith("ws://127.0.0.1:")
        client = Client(live.url).start()
        assert client.subscribed.wait(10), "channels not advertised"
        _until_subscribed(live, client)
        trace = Trace()
        live.attach(trace)
        result = run(TEXT, trace=trace, seed=4)
        client.join()
    assert client.subprotocol in SUBPROTOCOLS
    topics = {c["topic"]: c for c in client.channels.values()}
    assert set(topics) >= set(FIXED_TOPICS) | {f"/mentorguide/agents/{a}" for a in agents}
    for topic, schema in FIXED_TOPICS.items():
        assert topics[topic]["schemaName"] == schema
        assert topics[topic]["encoding"] == "json"
        assert json.loads(topics[topic]["schema"]) == SCHEMAS[schema]
    events = result.trace.events
    assert client.events == [{"t": e.get("t", 0.0), **e} for e in events]  # header at t=0
    # the same channels and counts as the MCAP export of the same trace
    expected = Counter(m.topic for m in channel_messages(events, room_from_tour(tour)))
    assert client.by_topic == expected
    assert live.sent == sum(expected.values())
    # wall-clock log times, spaced as the trace's times
    spacing = [(b - a) for a, b in zip(client.log_times, client.log_times[1:], strict=False)]
    assert spacing == [
        round(b.get("t", 0.0) * 1e9) - round(a.get("t", 0.0) * 1e9)
        for a, b in itertools.pairwise(events)
    ]
    assert abs(client.log_times[0] - time.time_ns()) < 60 * 1e9


def test_play_streams_while_the_scenario_plays(tmp_path: Path) -> None:
    """A real `mentorguide play --foxglove PORT` process, in real time: the client gets
    messages before the scenario ends."""
    scenario = tmp_path / "short.txt"
    scenario.write_text("Hello <anim:right_arm;wave;1> there, dear friends. <facial:joy> Good.")
    port = free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mentorguide",
            "play",
            str(scenario),
            "--quiet",
            "--foxglove",
            str(port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        client = Client(f"ws://127.0.0.1:{port}", wait_for_server=15).start()
        client.join(40)
        _out, err = proc.communicate(timeout=40)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert f"foxglove: live on ws://127.0.0.1:{port}" in err
    kinds = [e["event"] for e in client.events]
    assert "start" in kinds and kinds[-1] == "done"
    assert client.by_topic["/mentorguide/agents/right_arm"] >= 2
    assert client.by_topic["/mentorguide/speech"] > 0
    assert client.by_topic["/mentorguide/scene"] > 0


def test_foxglove_without_the_extra_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from mentorguide.cli import main

    for name in list(sys.modules):
        if name == "foxglove" or name.startswith("foxglove."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "foxglove", None)
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello <facial:joy> there.")
    assert main(["play", str(scenario), "--fast", "--foxglove", "0"]) == 2
    assert "pip install 'mentorguide[export]'" in capsys.readouterr().err


def test_a_busy_port_is_an_error_naming_it() -> None:
    from mentorguide.errors import ExportError

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ExportError, match=f"127.0.0.1:{port}"):
            FoxgloveLive(port=port).start()


def test_demo_streams_each_exhibit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mentorguide.cli import main

    assert main(["demo", "--fast", "--out", str(tmp_path), "--foxglove", "0"]) == 0
    assert "foxglove: live on ws://127.0.0.1:" in capsys.readouterr().err
