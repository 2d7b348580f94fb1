"""``mentorguide export``: formats by extension or flag, errors that say the fix."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

from mentorguide.cli import main
from mentorguide.errors import ExportError
from mentorguide.export import detect_format, export_trace


def _write(path: Path, events: list[dict[str, Any]]) -> Path:
    path.write_text("".join(json.dumps(e) + "\n" for e in events), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("out", "fmt"), [("a.mcap", "mcap"), ("a.eaf", "eaf"), ("a.csv", "csv"), ("bag", "rosbag2")]
)
def test_each_format_from_the_extension(
    out: str,
    fmt: str,
    scenario_traces: dict[str, list[dict[str, Any]]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    if fmt in ("mcap", "rosbag2"):
        pytest.importorskip("mcap" if fmt == "mcap" else "rosbags", reason="needs the export extra")
    trace = _write(tmp_path / "t.jsonl", scenario_traces["conflicts"])  # with a header line
    assert main(["export", str(trace), "--to", str(tmp_path / out)]) == 0
    assert f"{fmt} written to" in capsys.readouterr().out
    target = tmp_path / out
    assert target.is_dir() if fmt == "rosbag2" else target.is_file()
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left behind


def test_format_flag_wins_over_the_extension(
    tmp_path: Path, scenario_traces: dict[str, list[dict[str, Any]]]
) -> None:
    trace = _write(tmp_path / "t.jsonl", scenario_traces["soft_gripper"])
    assert main(["export", str(trace), "--to", str(tmp_path / "x.data"), "--format", "csv"]) == 0
    assert (tmp_path / "x.data").read_text().startswith("agent,action,source")


def test_a_second_export_replaces_the_first(
    tmp_path: Path, scenario_traces: dict[str, list[dict[str, Any]]]
) -> None:
    pytest.importorskip("rosbags", reason="needs the export extra")
    events = scenario_traces["soft_gripper"]
    export_trace(events, tmp_path / "bag")
    export_trace(events[:50], tmp_path / "bag")
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "bag") as reader:
        assert sum(1 for c, _, _ in reader.messages() if c.topic == "/mentorguide/events") == 50


@pytest.mark.parametrize("fmt", ["rosbag2", "csv"])
def test_a_folder_that_holds_other_files_is_never_replaced(
    fmt: str, tmp_path: Path, scenario_traces: dict[str, list[dict[str, Any]]]
) -> None:
    """``export T --to /tmp`` (a rosbag2 is a folder) deleted what /tmp held: the bag
    replaced the folder whole. Only a folder that is an earlier bag is replaced."""
    pytest.importorskip("rosbags", reason="needs the export extra")
    trace = _write(tmp_path / "t.jsonl", scenario_traces["soft_gripper"])
    folder = tmp_path / "results"
    (folder / "sub").mkdir(parents=True)
    (folder / "keep.txt").write_text("mine", encoding="utf-8")
    with (
        pytest.raises(ExportError, match="holds other files")
        if fmt == "rosbag2"
        else (pytest.raises(ExportError, match="is a folder"))
    ):
        export_trace(trace_events(trace), folder, fmt=fmt)
    assert (folder / "keep.txt").read_text(encoding="utf-8") == "mine" and (folder / "sub").is_dir()
    bag = tmp_path / "bag"
    export_trace(trace_events(trace), bag, fmt="rosbag2")
    export_trace(trace_events(trace), bag, fmt="rosbag2")  # an earlier bag is replaced
    assert sorted(p.name for p in bag.iterdir()) == ["bag.db3", "metadata.yaml"]


def test_a_trace_path_that_is_no_file_says_what_it_is(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``export /dev/zero`` and ``export FOLDER`` said 'no such file'."""
    for path, what in ((Path("/dev/zero"), "is a device"), (tmp_path, "is a folder")):
        assert main(["export", str(path), "--to", str(tmp_path / "x.csv")]) == 2
        err = capsys.readouterr().err
        assert what in err and "no such file" not in err and "--trace T.jsonl" in err
    assert main(["export", str(tmp_path / "none.jsonl"), "--to", str(tmp_path / "x.csv")]) == 2
    assert "no such file" in capsys.readouterr().err


def trace_events(path: Path) -> list[dict[str, Any]]:
    from mentorguide.trace import read_trace

    return read_trace(path)


def test_unknown_extension_names_the_choices(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = _write(tmp_path / "t.jsonl", [{"t": 0.0, "event": "done"}])
    assert main(["export", str(trace), "--to", str(tmp_path / "x.txt")]) == 2
    err = capsys.readouterr().err
    assert "x.txt" in err and "--format" in err and ".mcap" in err
    with pytest.raises(ExportError, match="unknown format"):
        detect_format("x.mcap", "bagpipe")


def test_missing_trace_and_bad_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", str(tmp_path / "none.jsonl"), "--to", str(tmp_path / "x.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.jsonl"
    bad.write_text("not json\n")
    assert main(["export", str(bad), "--to", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert "bad.jsonl:1" in err and "JSONL trace" in err
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize(("out", "module"), [("x.mcap", "mcap"), ("bag", "rosbags")])
def test_missing_extra_says_how_to_install_it(
    out: str,
    module: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    for name in list(sys.modules):
        if name == module or name.startswith(module + "."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)  # import now raises ImportError
    trace = _write(tmp_path / "t.jsonl", [{"t": 0.0, "event": "done"}])
    assert main(["export", str(trace), "--to", str(tmp_path / out)]) == 2
    err = capsys.readouterr().err
    assert "pip install 'mentorguide[export]'" in err and module in err
    assert not (tmp_path / out).exists()


def test_foxglove_before_the_file_says_what_to_do(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "s.txt"
    scenario.write_text("Hello <facial:joy> there.")
    with pytest.raises(SystemExit) as exc:
        main(["play", "--foxglove", str(scenario)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "expected a port number" in err and "before --foxglove" in err
