"""Hostile input from the command line: a clear error, bounded time and memory (issue 10 §4)."""

from __future__ import annotations

import io
import json
import os
import threading
from collections.abc import Callable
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


# ---------------------------------------------------------------------- files that are not files


def _within(seconds: float, fifo: Path | None, call: Callable[[], int]) -> int:
    """Run ``call``; if it blocks (on a FIFO), unblock it and fail instead of hanging."""
    result: list[int] = []
    worker = threading.Thread(target=lambda: result.append(call()), daemon=True)
    worker.start()
    worker.join(seconds)
    if worker.is_alive():
        if fifo is not None:
            with fifo.open("w") as fh:  # let the blocked open() return
                fh.write("")
        worker.join(5)
        pytest.fail(f"blocked for more than {seconds} s")
    return result[0]


def _kinds(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    fifo = tmp_path / "pipe.txt"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.txt"
    folder.mkdir()
    return {
        "folder": (folder, "is a folder"),
        "fifo": (fifo, "is a named pipe (FIFO)"),
        "device": (Path("/dev/zero"), "is a device"),
    }


@pytest.mark.parametrize("kind", ["folder", "fifo", "device"])
@pytest.mark.parametrize(
    "command",
    [
        ["play", "{}", "--fast"],
        ["lint", "{}"],
        ["metrics", "{}"],
        ["generate", "{}"],
        ["play", "-", "--fast", "--profile", "{}"],
        ["lint", "-", "--tour", "{}"],
    ],
    ids=["play", "lint", "metrics", "generate", "play-profile", "lint-tour"],
)
def test_a_folder_a_fifo_or_a_device_is_named_as_what_it_is(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    kind: str,
    command: list[str],
) -> None:
    # was: "no such file" for all three, and metrics blocked on the FIFO forever
    monkeypatch.setattr("sys.stdin", io.StringIO("Hello <facial:joy> there."))
    path, words = _kinds(tmp_path)[kind]
    argv = [a.replace("{}", str(path)) for a in command]
    code = _within(10, path if kind == "fifo" else None, lambda: main(argv))
    err = capsys.readouterr().err
    assert code == 2, err
    if command[0] == "generate" and kind == "folder":
        words = "not an exhibit folder (no meta.toml)"  # a folder is what generate takes
    assert f"{path}: {words}" in err
    assert "Traceback" not in err


def test_a_scenario_over_the_size_limit_is_refused_before_parsing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # was: a 50 MB scenario took play --fast to 3.26 GB
    src = tmp_path / "big.txt"
    sentence = "Hello <facial:joy> there, and welcome to the lab.\n"
    src.write_text(sentence * (1024 * 1024 // len(sentence) + 1), encoding="utf-8")
    for argv in (["play", str(src), "--fast"], ["lint", str(src)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"{src}:" in err and "over the limit of 1048576 bytes" in err
        assert "--max-bytes" in err
    assert main(["lint", str(src), "--max-bytes", "2M"]) == 0  # the option raises it
    capsys.readouterr()


def test_stdin_over_the_size_limit_is_refused(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("x" * 2000))
    assert main(["lint", "-", "--max-bytes", "1000"]) == 2
    err = capsys.readouterr().err
    assert "<stdin>" in err and "over the limit of 1000 bytes" in err and "--max-bytes" in err


def test_a_line_over_the_line_limit_is_refused_with_its_number(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "long.txt"
    src.write_text("Hello.\nHi " + "a" * 70_000 + " there.\n", encoding="utf-8")
    for argv in (["play", str(src), "--fast"], ["lint", str(src)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"{src}:2: a line of 70010 characters is over the limit of 65536" in err
        assert "--max-line" in err
    assert main(["lint", str(src), "--max-line", "128K"]) == 0
    capsys.readouterr()


def test_lint_does_not_echo_a_huge_parameter(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # was: a 1 MB parameter came back 5.4 MB of lint output
    src = tmp_path / "p.txt"
    src.write_text(f"Hi <facial:{'x' * 60_000}> there.\n", encoding="utf-8")
    assert main(["lint", str(src)]) == 1
    out = capsys.readouterr().out
    assert "unknown-name" in out and len(out) < 2000


def test_a_non_utf8_profile_is_reported_with_the_profile_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # was: ".../scenario.txt: not UTF-8 text" (the wrong file)
    src = tmp_path / "scenario.txt"
    src.write_text("Hello <facial:joy> there.", encoding="utf-8")
    profile = tmp_path / "robot.toml"
    profile.write_bytes(b'[robot]\nname = "R\xff"\n')
    tour = tmp_path / "tour.toml"
    tour.write_bytes(b'name = "T\xfe"\n')
    for argv, bad in (
        (["play", str(src), "--fast", "--profile", str(profile)], profile),
        (["lint", str(src), "--profile", str(profile)], profile),
        (["play", str(src), "--fast", "--tour", str(tour)], tour),
        (["lint", str(src), "--tour", str(tour)], tour),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"{bad}: not UTF-8 text" in err, err
        assert "scenario.txt" not in err
