"""Helpers for console tests: a trace from a real virtual-time run, a free port."""

from __future__ import annotations

from pathlib import Path

import pytest

from _support import free_port
from mentorguide.player.session import default_tour, run
from mentorguide.tour import bundled_corpus_path
from mentorguide.trace import TraceEvent

__all__ = ["SCENARIO", "free_port", "played", "trace_file"]

SCENARIO = bundled_corpus_path() / "mentor1_robot" / "scenario.txt"


@pytest.fixture(scope="session")
def played() -> list[TraceEvent]:
    """The bundled MENTOR-1 exhibit played in virtual time (words recorded)."""
    return run(SCENARIO.read_text(encoding="utf-8"), tour=default_tour()).events


@pytest.fixture()
def trace_file(tmp_path: Path, played: list[TraceEvent]) -> Path:
    from mentorguide.trace import write_trace

    return write_trace(played, tmp_path / "run.jsonl")
