"""A real-clock trace says when its t = 0 was (header ``started``), so an export lines
up with a camera's video; a virtual-clock trace starts at the epoch."""

from __future__ import annotations

import time
from datetime import datetime
from pathlib import Path

import pytest

from mentorguide.backends.sim import SimRobot
from mentorguide.cli import main
from mentorguide.clock import LoopClock, RealClock, VirtualClock
from mentorguide.export import base_ns
from mentorguide.guide import TourRunner
from mentorguide.player.speech import TimingModel
from mentorguide.profile import load_profile
from mentorguide.tour import load_corpus
from mentorguide.trace import Trace, read_trace, wall_start


def _unix(iso: str) -> float:
    return datetime.fromisoformat(iso).timestamp()


def test_play_in_real_time_records_when_it_started(tmp_path: Path) -> None:
    scenario = tmp_path / "hi.txt"
    scenario.write_text("Hello <facial:joy> there.")
    before = time.time()
    assert main(["play", str(scenario), "--quiet", "--trace", str(tmp_path / "t.jsonl")]) == 0
    after = time.time()
    events = read_trace(tmp_path / "t.jsonl")
    head = events[0]
    assert head["event"] == "header" and head["clock"] == "real"
    started = _unix(head["started"])
    assert before - 0.01 <= started <= after
    # the export's log times are wall-clock: started + t
    assert base_ns(head) == round(started * 1e9)
    assert main(["play", str(scenario), "--fast", "--trace", str(tmp_path / "v.jsonl")]) == 0
    virtual = read_trace(tmp_path / "v.jsonl")[0]
    assert "started" not in virtual and base_ns(virtual) == 0


def test_a_real_time_tour_records_when_it_started(tmp_path: Path) -> None:
    (tmp_path / "tour.toml").write_text(
        'name = "one stop"\n[[exhibit]]\nid = "vase"\ntitle = "A vase"\nposition = [2.0, 1.0, 1.0]\n'
    )
    folder = tmp_path / "vase"
    folder.mkdir()
    (folder / "meta.toml").write_text('id = "vase"\ntitle = "A vase"\nposition = [2.0, 1.0, 1.0]\n')
    (folder / "description.txt").write_text("A vase.")
    (folder / "scenario.txt").write_text("A vase <facial:joy> here.")
    corpus = load_corpus(tmp_path)
    profile = load_profile("mentor1")

    async def tour() -> Trace:
        clock = LoopClock()
        trace = Trace(clock.now)
        runner = TourRunner(
            corpus,
            profile,
            SimRobot(profile),
            clock=clock,
            trace=trace,
            speech=TimingModel(clock, words=False),
            header={"schema": 2, "clock": "real", "tour": corpus.tour.name},
        )
        await runner.run()
        return trace

    before = time.time()
    trace = RealClock().run(tour())
    head = trace.events[0]
    assert head["event"] == "header"
    assert before - 0.01 <= _unix(head["started"]) <= time.time()


def test_wall_origin_is_none_in_virtual_time() -> None:
    async def origin() -> float | None:
        return LoopClock().wall_origin()

    assert VirtualClock().run(origin()) is None
    assert wall_start(None) == {}
    real = RealClock().run(origin())
    assert real is not None and real == pytest.approx(time.time(), abs=5)
