"""``mentorguide lint``: compiler-style output, exit codes, and the --json object."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.tour import Corpus


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.txt"
    path.write_text(text, encoding="utf-8")
    return path


def test_clean_scenario_exits_zero(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, "Hello <facial:joy> world <anim:head;nodding;1>.")
    assert main(["lint", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.strip().endswith("2 valid tags, 0 errors, 0 warnings")


def test_warnings_are_compiler_style_with_source_and_caret(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, "line one\nSay **<facial:joy>** now <anim:head;noding;2>.")
    assert main(["lint", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (
        f"{path}:2:5: warning[wrapper]: markdown bold around the tag removed; "
        "**<facial:joy>** became <facial:joy>"
    )
    assert lines[1] == "  | Say **<facial:joy>** now <anim:head;noding;2>."
    assert lines[2] == "  |     ^"
    assert lines[3] == "  = fix: <facial:joy>"
    assert lines[4].startswith(f"{path}:2:37: warning[near-miss]: head animation 'noding'")
    assert lines[6] == "  | " + " " * 36 + "^"


def test_errors_exit_one(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, "Hi <facial:excited> and <exh:nowhere>")
    assert main(["lint", str(path)]) == 1
    out = capsys.readouterr().out
    assert f"{path}:1:12: error[unknown-name]:" in out
    assert "0 valid tags, 2 errors, 0 warnings" in out  # the bundled tour has no "nowhere"


def test_tour_checks_exhibits(
    tmp_path: Path, corpus: Corpus, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, "Hi <exh:nowhere> and <exh:soft_griper>")
    tour = corpus.folder / "tour.toml"
    assert main(["lint", str(path), "--tour", str(tour)]) == 1
    out = capsys.readouterr().out
    assert "error[unknown-exhibit]" in out and "warning[near-miss]" in out


def test_json_object(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, "<FACIAL:joy> Привет <look:listener><pause:1> <dance:x>!")
    assert main(["lint", "--json", str(path)]) == 1
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"text", "tags", "diagnostics"}
    assert data["text"] == " Привет  !"
    assert [t["canonical"] for t in data["tags"]] == [
        "<facial:joy>",
        "<look:listener>",
        "<pause:1>",
    ]
    first = data["tags"][0]
    assert first == {
        "type": "facial",
        "params": ["joy"],
        "canonical": "<facial:joy>",
        "agent": "emotion",
        "offset": 0,
        "line": 1,
        "col": 1,
    }
    assert data["tags"][1]["agent"] == "head" and data["tags"][2]["agent"] is None
    assert data["tags"][1]["offset"] == len(" Привет ")
    for d in data["diagnostics"]:
        assert set(d) == {"severity", "code", "message", "line", "col", "fix"}
    assert [d["code"] for d in data["diagnostics"]] == ["case", "unknown-type"]


def test_corpus_scenarios_exit_codes(corpus: Corpus, capsys: pytest.CaptureFixture[str]) -> None:
    for e in corpus.exhibits:
        assert e.expected is not None
        has_drop = any(m.kind == "drop" for m in e.expected.mistakes)
        assert main(["lint", str(e.folder / "scenario.txt")]) == (1 if has_drop else 0)
        assert main(["lint", str(e.folder / "baseline.txt")]) == 0
    capsys.readouterr()


def test_missing_file_is_exit_two(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["lint", str(tmp_path / "nope.txt")]) == 2
    err = capsys.readouterr().err
    assert "nope.txt: no such file" in err


def test_bad_profile_is_exit_two(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, "<facial:joy>")
    assert main(["lint", str(path), "--profile", str(tmp_path / "none.toml")]) == 2
    assert "file not found" in capsys.readouterr().err


_MAIN = "import sys; from mentorguide.cli import main; sys.exit(main())"


def test_console_script_reads_stdin() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", _MAIN, "lint", "-"],
        input="A <anim:right_hand;wave> b",
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "<stdin>:1:9: warning[synonym]" in proc.stdout
    assert "warning[default-param]" in proc.stdout


def test_paper_listing_lints_clean_with_warnings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paper = Path(__file__).resolve().parents[3] / "shared" / "paper" / "000_8b1df26e8d4c5b21.txt"
    if not paper.is_file():
        pytest.skip("the paper is not beside the repository")
    listing = paper.read_text(encoding="utf-8").split("\\begin{lstlisting}")[1]
    path = _write(tmp_path, listing.split("\\end{lstlisting}")[0])
    assert main(["lint", str(path)]) == 0
    out = capsys.readouterr().out
    assert "11 valid tags, 0 errors, 14 warnings" in out  # 11 wrappers, 3 LaTeX escapes
    assert main(["lint", "--json", str(path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["tags"]) == 11
    assert "textbf" not in data["text"] and "(*@" not in data["text"]


@pytest.mark.parametrize(
    "text",
    [
        "Hi <exh:nowhere> there.",
        "Hi <look:nowhere> and <turn:nowhere> there.",
        "Hi <exh:soft_gripper> there.",
        "Hello <facial:joy> there <anim:right_arm;wave;1>.",
        "Bad <facial:excited> tag.",
    ],
)
def test_lint_and_play_agree(text: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 10: `lint x.txt` said 0 errors for <exh:nowhere> while `play --fast` refused
    it; both check against the same tour now (``--tour`` or the bundled one)."""
    f = tmp_path / "x.txt"
    f.write_text(text, encoding="utf-8")
    linted = main(["lint", str(f)])
    played = main(["play", str(f), "--fast", "--quiet"])
    capsys.readouterr()
    assert linted in (0, 1) and played in (0, 1)
    assert linted == played, f"lint exit {linted}, play exit {played}"


def test_lint_names_an_exhibit_the_default_tour_lacks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "x.txt"
    f.write_text("Hi <exh:nowhere> there.", encoding="utf-8")
    assert main(["lint", str(f)]) == 1
    out = capsys.readouterr().out
    assert "nowhere" in out and "1 error" in out


def test_lint_imports_no_network_or_event_loop_modules(tmp_path: Path) -> None:
    """Issue 15: a lint pays only for what it uses: httpx, ssl, asyncio and zenoh stay
    unimported in a whole ``mentorguide lint`` process (asyncio came back once through a
    shared CLI helper and once through the player's system names)."""
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello <facial:joy> there.", encoding="utf-8")
    out = _lint_in_a_process(
        scenario, "print([m for m in ('httpx', 'ssl', 'asyncio', 'zenoh') if m in sys.modules])"
    )
    assert out[-1] == "[]"


def _lint_in_a_process(scenario: Path, then: str, env: dict[str, str] | None = None) -> list[str]:
    """The output lines of a fresh ``mentorguide lint SCENARIO`` process, then of ``then``
    run in it (``before``: the modules loaded before the lint began)."""
    probe = (
        "import runpy, sys\n"
        # pydantic's plugin loader imports importlib.metadata in any case; from Python 3.13
        # on that imports json: what was loaded before the lint is not the lint's doing
        "import importlib.metadata\n"
        "before = set(sys.modules)\n"
        "sys.argv = ['mentorguide', 'lint', sys.argv[1]]\n"
        "try:\n    runpy.run_module('mentorguide', run_name='__main__')\n"
        "except SystemExit:\n    pass\n" + then
    )
    return subprocess.run(
        [sys.executable, "-c", probe, str(scenario)],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    ).stdout.splitlines()


def test_lint_skips_the_pydantic_plugin_scan_unless_the_user_set_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 15: a lint sets PYDANTIC_DISABLE_PLUGINS=1 while it runs (pydantic's plugin
    scan reads every installed distribution's metadata), unless the user set it: then
    theirs holds (empty: plugins load). In-process, the variable is gone afterwards."""
    scenario = _write(tmp_path, "Hello <facial:joy> there.")
    then = (
        "import os, pydantic.plugin._loader as p\n"
        "print(p._plugins is None, os.environ.get('PYDANTIC_DISABLE_PLUGINS'))"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    assert _lint_in_a_process(scenario, then, env)[-1] == "True None"  # never scanned
    theirs = {**env, "PYDANTIC_DISABLE_PLUGINS": ""}
    assert _lint_in_a_process(scenario, then, theirs)[-1] == "False "  # scanned, kept
    monkeypatch.delenv("PYDANTIC_DISABLE_PLUGINS", raising=False)
    assert main(["lint", str(scenario)]) == 0
    assert "PYDANTIC_DISABLE_PLUGINS" not in os.environ
    monkeypatch.setenv("PYDANTIC_DISABLE_PLUGINS", "logfire")
    assert main(["lint", str(scenario)]) == 0
    assert os.environ["PYDANTIC_DISABLE_PLUGINS"] == "logfire"
    assert "1 valid tag, 0 errors" in capsys.readouterr().out


def test_lint_offers_every_player_system() -> None:
    from mentorguide.cli.lint import SYSTEM_NAMES
    from mentorguide.player import SYSTEMS

    assert tuple(SYSTEMS) == SYSTEM_NAMES


def test_a_clean_lint_loads_only_what_it_uses(tmp_path: Path) -> None:
    """Issue 15: a lint of plain tags never imports lark (plain tags take the shortcut:
    no grammar), and leaves the speech protocols, secret scrubbing (errors only),
    difflib (a misspelt tour key only) and json (``--json`` only) unimported."""
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello <facial:joy> there <anim:head;nodding;1>.", encoding="utf-8")
    out = _lint_in_a_process(
        scenario,
        "unused = ('lark', 'mentorguide.language.grammar_reader', 'mentorguide.protocols',\n"
        "          'mentorguide._secrets', 'difflib', 'json')\n"
        "loaded = [m for m in unused if m in sys.modules and m not in before]\n"
        "print(loaded)",
    )
    assert "2 valid tags, 0 errors" in out[-2]
    assert out[-1] == "[]"


def test_a_tag_that_is_not_plain_is_read_by_the_grammar(tmp_path: Path) -> None:
    """The other side: a tag with spaces inside is read by the grammar (lark imported)."""
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello < facial : joy > there.", encoding="utf-8")
    out = _lint_in_a_process(scenario, "print('lark' in sys.modules)")
    assert out[-1] == "True"
