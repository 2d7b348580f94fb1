"""Hostile input from the command line: a clear error, bounded time and memory (issue 10 §4)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.tour import Corpus

UNBOUNDED = (
    "Hello <pause:1e308> there <pause:99999999999999999999> and <pause:1e6> "
    "<look:1e300,1e300,1e300> <turn:1e300> friends."
)


def test_play_refuses_unbounded_numbers_and_repair_plays_without_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # was: an OverflowError traceback (1e308) or 0.9 GB and a run that never ended (1e6)
    src = tmp_path / "s.txt"
    src.write_text(UNBOUNDED, encoding="utf-8")
    assert main(["play", str(src), "--fast"]) == 1
    err = capsys.readouterr().err
    assert err.count("error[out-of-range]") == 5 and "at most 30 s" in err
    trace = tmp_path / "t.jsonl"
    assert main(["play", str(src), "--fast", "--repair", "--trace", str(trace)]) == 0
    events = [json.loads(line) for line in trace.read_text(encoding="utf-8").splitlines()]
    done = [e for e in events if e["event"] == "done"]
    assert done and done[0]["t"] < 20  # a few seconds of speech, not 1e6 s of silence
    assert not [e for e in events if e["event"] == "request" and e.get("source") == "scenario"]


def test_an_llm_reply_with_unbounded_numbers_is_not_stored_as_is(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], corpus: Corpus
) -> None:
    folder = corpus.get("soft_gripper").folder
    narrative = (corpus.get("soft_gripper").description.split(".")[0] + ".").strip()
    tagged = f"<pause:99999999> <look:1e300,1e300,1e300> <turn:1e300> {narrative}"
    replies = [FakeReply.answer(narrative)] * 4 + [FakeReply.answer(tagged)] * 4
    with FakeChatServer(replies) as server:
        code = main(
            [
                "generate",
                str(folder),
                "--llm",
                "openai",
                "--base-url",
                server.base_url,
                "--repair-rounds",
                "0",
                "--store",
                str(tmp_path),
                "--length",
                str(len(narrative)),
            ]
        )
    out, _ = capsys.readouterr()
    assert code == 0
    saved = list(tmp_path.rglob("*.txt"))
    assert saved, "the scenario was stored"
    for text in (out, *(p.read_text(encoding="utf-8") for p in saved)):
        assert "1e300" not in text and "99999999" not in text
