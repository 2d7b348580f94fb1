"""A question over the Zenoh operator key in a real two-process tour (``sim-robot --zenoh``
+ ``tour --backend zenoh``): asked while the first exhibit is presented, answered there."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("zenoh", reason="eclipse-zenoh is not installed")

from _support import zenoh_endpoint
from mentorguide.backends.zenoh import import_zenoh, zenoh_config
from mentorguide.trace import read_trace

from ..backends.conftest import RobotProcess, sim_robot_process  # noqa: F401
from ..guide.conftest import short_corpus, start_tour_over_zenoh

pytestmark = pytest.mark.zenoh


def test_a_question_on_the_zenoh_key_is_answered_at_the_exhibit(
    tmp_path: Path,
    sim_robot_process: Callable[..., RobotProcess],  # noqa: F811
) -> None:
    endpoint = zenoh_endpoint()
    sim_robot_process("--zenoh", endpoint)
    corpus = short_corpus(tmp_path)
    (corpus / "first" / "scenario.txt").write_text(
        "This <exh:first> is the first exhibit. It is small and light, and we built it "
        "ourselves in the laboratory. It is also the oldest thing we have.",
        encoding="utf-8",
    )
    (corpus / "first" / "description.txt").write_text(
        "The first exhibit is small. It weighs three kilograms.", encoding="utf-8"
    )
    trace = tmp_path / "tour.jsonl"
    zenoh = import_zenoh()
    session = zenoh.open(zenoh_config(mode="client", connect=[endpoint]))
    asked = threading.Event()
    results: list[dict[str, Any]] = []
    question = {"command": "question", "person": 1, "text": "How much does it weigh?"}

    def on_trace(sample: Any) -> None:
        event = json.loads(sample.payload.to_bytes())
        # asked once the exhibit's pointing gesture is over (the head is free then; a
        # question during it is answered too, the gaze following when the head is free)
        pointed = event.get("event") == "complete" and event.get("action") == "exh:first"
        if pointed and not asked.is_set():
            asked.set()
            session.put("mentorguide/mentor_1/operator", json.dumps(question).encode())

    subs = [
        session.declare_subscriber("mentorguide/mentor_1/trace", on_trace),
        session.declare_subscriber(
            "mentorguide/mentor_1/operator/result",
            lambda s: results.append(json.loads(s.payload.to_bytes())),
        ),
    ]
    proc = start_tour_over_zenoh(corpus, endpoint, trace)
    try:
        _out, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for sub in subs:
            sub.undeclare()
        time.sleep(0.1)
        session.close()
    assert proc.returncode == 0, err
    assert asked.is_set()
    events = read_trace(trace)
    (operator,) = [e for e in events if e["event"] == "operator"]
    assert operator["source"] == "zenoh" and operator["result"] == "accepted"
    (answer,) = [e for e in events if e["event"] == "answer"]
    assert answer["exhibit"] == "first" and answer["person"] == 1
    assert answer["text"] == "It weighs three kilograms." and answer["source"] == "offline"
    (pause,) = [e for e in events if e["event"] == "pause"]
    looks = [
        e
        for e in events
        if e["event"] == "start" and e.get("action") == "look:listener" and e["t"] >= pause["t"]
    ]
    assert looks and looks[0]["person"] == 1
    assert any(r.get("result") == "accepted" for r in results)
