"""Reference traces: the full stack in virtual time writes, event for event, the trace it
wrote when the reference was recorded.

Speed work on the forest, the trace, the clock and the player (bench/) must leave every
trace byte-identical; this is the test that says so. A change that *means* to change
behaviour (a new rule, a new trace field) regenerates the references and commits them:

    MENTORGUIDE_UPDATE_REFERENCE=1 python -m pytest tests/player/test_reference_traces.py

The header line (version, backend) is not compared; every other line is, byte for byte.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from mentorguide.player import run
from mentorguide.profile import Profile
from mentorguide.tour import Corpus

REFERENCE = Path(__file__).resolve().parent.parent / "data" / "reference_traces"
CASES = [
    (exhibit, system)
    for exhibit in ("mentor1_robot", "quadruped_robot", "exoskeleton")
    for system in ("multiagent", "baseline")
]


def _lines(jsonl: str) -> list[str]:
    return [line for line in jsonl.splitlines() if json.loads(line).get("event") != "header"]


@pytest.mark.parametrize(("exhibit", "system"), CASES)
def test_trace_is_byte_identical_to_the_reference(
    exhibit: str, system: str, corpus: Corpus, profile: Profile
) -> None:
    entry = corpus.get(exhibit)
    text = entry.scenario if system == "multiagent" else entry.baseline
    assert text
    result = run(text, profile=profile, tour=corpus.tour, seed=3, system=system, fast=True)
    produced = result.trace.to_jsonl()
    path = REFERENCE / f"{exhibit}.{system}.jsonl"
    if os.environ.get("MENTORGUIDE_UPDATE_REFERENCE"):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(produced, encoding="utf-8")
    assert path.is_file(), f"{path} is missing: record it with MENTORGUIDE_UPDATE_REFERENCE=1"
    expected = _lines(path.read_text(encoding="utf-8"))
    got = _lines(produced)
    for i, (a, b) in enumerate(zip(expected, got, strict=False)):
        assert a == b, (
            f"{path.name}: event {i + 1} differs from the reference\n  reference: {a}\n"
            f"  now:       {b}\nIf the behaviour change is intended, regenerate the "
            "references (see this module's docstring); speed work must never need to."
        )
    assert len(got) == len(expected), f"{path.name}: {len(got)} events, reference {len(expected)}"
