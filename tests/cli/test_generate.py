"""``mentorguide generate``: offline, against a local server, and with the endpoint dead."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.cli.generate import EXIT_FALLBACK
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.tour import Corpus

NARRATIVE = (
    "Hello and welcome! In front of you is our soft gripper. It has three silicone fingers "
    "that bend when air is pumped in. It can pick up a potato chip without breaking it. "
    "Would you like to try it yourself?"
)
TAGGED = (
    "<anim:right_arm;wave;1> Hello and welcome! <exh:soft_gripper> In front of you is our soft "
    "gripper. It has three silicone fingers that bend when air is pumped in. It can pick up a "
    "potato chip without breaking it. <facial:question> Would you like to try it yourself?"
)


def test_offline_exhibit_folder(
    corpus: Corpus, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = corpus.get("3d_printer_lab").folder
    code = main(["generate", str(folder), "--length", "500", "--store", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0
    assert "<exh:3d_printer_lab>" in out
    saved = tmp_path / "3d_printer_lab" / "en-humorous-schoolchildren-500.txt"
    assert f"saved: {saved}" in err
    assert saved.read_text(encoding="utf-8").strip() == out.strip()
    stages = [line[2:].split(":")[0] for line in err.splitlines() if line.startswith("· ")]
    assert stages == ["narrative", "narrative", "tagging", "lint", "done"]


def test_description_text_with_overrides(capsys: pytest.CaptureFixture[str]) -> None:
    text = (
        "Pixel is a robot dog. It walks on four legs. It can climb a small step. Children love it."
    )
    args = ["generate", text, "--length", "120", "--style", "formal", "--exhibit"]
    code = main([*args, "quadruped_robot"])  # an exhibit of the tour play uses
    out, err = capsys.readouterr()
    assert code == 0 and "<exh:quadruped_robot>" in out
    assert "not saved" in err
    assert main([*args, "pixel"]) == 0  # no such exhibit in the tour: no tag to point with
    assert "<exh:" not in capsys.readouterr().out


def test_openai_against_local_server(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    corpus: Corpus,
) -> None:
    monkeypatch.setenv("MG_CLI_KEY", "sk-cli-SECRET")
    replies = [FakeReply.answer(NARRATIVE), FakeReply.answer(TAGGED)]
    with FakeChatServer(replies) as server:
        code = main(
            [
                "generate",
                str(corpus.get("soft_gripper").folder),
                "--llm",
                "openai",
                "--base-url",
                server.base_url,
                "--model",
                "local-model",
                "--api-key-env",
                "MG_CLI_KEY",
                "--length",
                "200",
                "--store",
                str(tmp_path),
                "--retries",
                "0",
            ]
        )
    out, err = capsys.readouterr()
    assert code == 0, err
    assert out.strip() == TAGGED
    assert len(server.requests) == 2
    sidecar = next(tmp_path.rglob("*.json"))
    meta = json.loads(sidecar.read_text(encoding="utf-8"))
    assert meta["model"] == "local-model" and meta["base_url"] == server.base_url
    everything = out + err + "".join(p.read_text(encoding="utf-8") for p in tmp_path.rglob("*.*"))
    assert "sk-cli-SECRET" not in everything
    assert server.requests[0].headers["authorization"] == "Bearer sk-cli-SECRET"


def test_dead_endpoint_prints_fallback(
    corpus: Corpus, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = main(
        [
            "generate",
            str(corpus.get("mentor1_robot").folder),
            "--llm",
            "openai",
            "--base-url",
            f"http://127.0.0.1:{port}/v1",
            "--store",
            str(tmp_path),
        ]
    )
    out, err = capsys.readouterr()
    assert code == EXIT_FALLBACK
    assert "Shall we begin?" in out  # the hand-written base scenario
    assert "connection failed" in err and "base scenario" in err
    assert "scenario.txt" in err
    # issue 10: the warning was printed twice and said "playing" (generate plays nothing)
    assert err.count("connection failed") == 1 and "playing" not in err
    assert "mentorguide: warning: generation failed" in err and "using the hand-written" in err


def test_not_an_exhibit_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["generate", str(tmp_path)])
    assert code == 2
    assert "no meta.toml" in capsys.readouterr().err


@pytest.mark.parametrize("arg", ["nosuch_folder/", "corpus/nosuch", "notes.txt"])
def test_a_mistyped_path_is_an_error_not_a_description(
    arg: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["generate", arg]) == 2
    out, err = capsys.readouterr()
    assert f"{arg}: no such exhibit folder or description file" in err
    assert out == ""


def test_a_one_word_description_is_still_a_description(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["generate", "Robots.", "--length", "60"]) == 0
    assert "Robots." in capsys.readouterr().out


def test_negative_length_names_the_flag(corpus: Corpus, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["generate", str(corpus.get("soft_gripper").folder), "--length", "-5"])
    assert code == 2
    err = capsys.readouterr().err
    assert "--length: must be > 0" in err and "validation error" not in err


def test_a_binary_description_file_names_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "d.txt"
    path.write_bytes(b"A robot \xf0\x28\x8c\x28 dog.")
    assert main(["generate", str(path)]) == 2
    assert f"{path}: not UTF-8 text" in capsys.readouterr().err


def test_userinfo_in_base_url_is_refused_and_nothing_is_sent(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MG_CLI_KEY", "sk-cli-SECRET-123456")
    with FakeChatServer([FakeReply.answer(NARRATIVE), FakeReply.answer(TAGGED)]) as server:
        code = main(
            [
                "generate",
                NARRATIVE,
                "--llm",
                "openai",
                "--api-key-env",
                "MG_CLI_KEY",
                "--base-url",
                f"http://user:hunter2@127.0.0.1:{server.port}/v1",
            ]
        )
        sent = server.requests
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert "user name or password" in err and "MG_CLI_KEY" in err
    assert "hunter2" not in err and "sk-cli-SECRET" not in err
    assert sent == []  # not silently sent as Basic auth


def test_max_conflicts_flag_sends_conflicts_back_and_stores_them(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    corpus: Corpus,
) -> None:
    monkeypatch.setenv("MG_CLI_KEY", "sk-cli-SECRET")
    clash = TAGGED.replace("Hello and welcome!", "Hello <anim:right_arm;beckon;1> and welcome!")
    replies = [FakeReply.answer(NARRATIVE), FakeReply.answer(clash), FakeReply.answer(TAGGED)]
    folder = str(corpus.get("soft_gripper").folder)
    with FakeChatServer(replies) as server:
        argv = ["generate", folder, "--llm", "openai", "--base-url", server.base_url,
                "--api-key-env", "MG_CLI_KEY", "--length", "200", "--store", str(tmp_path),
                "--retries", "0"]  # fmt: skip
        assert main(argv) == 0
    out, err = capsys.readouterr()
    assert out.strip() == TAGGED and len(server.requests) == 3
    assert "would be ignored" in server.requests[2].messages[-1]["content"]
    assert "simulate: 1 ignored" in err
    meta = json.loads(next(tmp_path.rglob("*.json")).read_text(encoding="utf-8"))
    assert (meta["conflicts"]["before"], meta["conflicts"]["after"]) == (1, 0)
    assert main(["generate", folder, "--max-conflicts", "-1"]) == 2
    assert "--max-conflicts" in capsys.readouterr().err


@pytest.mark.parametrize(
    "description",
    [
        "Pixel is a robot dog that walks on four legs and weighs twelve kilograms.",
        "This is a soft gripper: three silicone fingers that curl when inflated.",
        "Перед вами робот-собака Пиксель, он весит двенадцать килограммов.",
        "A vintage calculator.",
    ],
)
def test_a_generated_scenario_always_plays(
    description: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 10: `generate "Pixel is a robot dog…" | play - --fast` was refused: the
    offline generator wrote a placeholder <exh:exhibit> and its own lint, without a tour,
    said 0 errors. Generation now checks against the tour play uses."""
    assert main(["generate", description]) == 0
    text = capsys.readouterr().out
    assert "<exh:exhibit>" not in text
    scenario = tmp_path / "generated.txt"
    scenario.write_text(text, encoding="utf-8")
    assert main(["lint", str(scenario)]) == 0
    assert main(["play", str(scenario), "--fast", "--quiet"]) == 0
    capsys.readouterr()
