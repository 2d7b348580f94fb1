"""``mentorguide metrics`` and ``mentorguide experiment`` from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.tour import Corpus
from mentorguide.trace import write_trace

from .test_metrics import ISSUE_KEYS, _basic


def _corpus_with(corpus_dir: Path, tmp_path: Path, exhibits: list[str]) -> Path:
    """A small corpus: the shared tour and only the named exhibit folders."""
    import shutil

    root = tmp_path / "corpus"
    root.mkdir()
    shutil.copy(corpus_dir / "tour.toml", root / "tour.toml")
    for name in exhibits:
        shutil.copytree(corpus_dir / name, root / name)
    return root


def test_metrics_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_trace(_basic().sorted(), tmp_path / "run.jsonl")
    assert main(["metrics", str(path), "--json"]) == 0
    (data,) = json.loads(capsys.readouterr().out)["traces"]
    assert [k for k in data if k in ISSUE_KEYS] == ISSUE_KEYS
    assert data["interrupted"] == 1 and data["idle_right_arm_pct"] == pytest.approx(75.0)


def test_metrics_json_has_one_shape_and_integer_counts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 10: an object for one trace, a list for several; counts as floats (0.0)."""
    from mentorguide.experiment.metrics import INT_KEYS

    a = write_trace(_basic().sorted(), tmp_path / "a.jsonl")
    b = write_trace(_basic().sorted(), tmp_path / "b.jsonl")
    shapes = []
    for paths in ([a], [a, b]):
        assert main(["metrics", *map(str, paths), "--json"]) == 0
        data = json.loads(capsys.readouterr().out)
        assert list(data) == ["traces"] and len(data["traces"]) == len(paths)
        for entry, path in zip(data["traces"], paths, strict=True):
            assert (entry["trace"], entry["kind"], entry["header"]) == (str(path), "scenario", None)
            for key in INT_KEYS:
                assert type(entry[key]) is int, (key, entry[key])
        shapes.append([sorted(e) for e in data["traces"]])
    assert shapes[0][0] == shapes[1][0] == shapes[1][1]


def test_metrics_table_and_timeline(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = write_trace(_basic().sorted(), tmp_path / "a.jsonl")
    b = write_trace(_basic().sorted()[:5], tmp_path / "b.jsonl")
    html = tmp_path / "t.html"
    assert main(["metrics", str(a), str(b), "--timeline", str(html)]) == 0
    out = capsys.readouterr()
    lines = out.out.splitlines()
    assert lines[0].split()[-2:] == ["a", "b"]
    assert any(line.startswith("Interrupted actions, pcs") for line in lines)
    assert html.is_file() and "timeline written" in out.err


def test_metrics_bad_trace_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0, "event": "speech_start"}\nnot json\n', encoding="utf-8")
    assert main(["metrics", str(bad)]) == 2
    assert "bad.jsonl:2" in capsys.readouterr().err
    assert main(["metrics", str(tmp_path / "missing.jsonl")]) == 2


def test_experiment_json_and_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from tests.conftest import corpus_path

    root = _corpus_with(corpus_path(), tmp_path, ["soft_gripper", "quadruped_robot"])
    out = tmp_path / "out"
    assert main(["experiment", str(root), "--seeds", "2", "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert set(data["systems"]) == {"baseline", "multiagent"}
    assert all(k in data["systems"]["multiagent"] for k in ISSUE_KEYS)
    assert len(data["runs"]) == 2 * 2 * 2
    assert "[  8/8]" in captured.err  # progress on stderr
    assert len(list((out / "traces").glob("*.jsonl"))) == 8
    for name in ("report.html", "runs.csv", "scenarios.csv", "table.txt"):
        assert (out / name).is_file()


def test_experiment_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], corpus: Corpus
) -> None:
    root = _corpus_with(corpus.folder, tmp_path, ["soft_gripper"])
    assert main(["experiment", str(root), "--seeds", "1", "--quiet"]) == 0
    out = capsys.readouterr()
    assert "Relative" not in out.out and "Change, %" in out.out
    assert "Total actions, pcs ↑" in out.out and out.err == ""


def test_experiment_refuses_zero_seeds_and_a_non_corpus(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["experiment", str(tmp_path), "--seeds", "0"]) == 2
    assert main(["experiment", str(tmp_path)]) == 2
    assert "not a corpus" in capsys.readouterr().err


def test_two_seeds_give_different_traces(corpus: Corpus, tmp_path: Path) -> None:
    """Issue 10: s0 and s1 were byte-identical (the chosen listener was not recorded)."""
    from mentorguide.trace import header, read_trace, timed

    root = _corpus_with(corpus.folder, tmp_path, ["soft_gripper"])
    out = tmp_path / "out"
    assert main(["experiment", str(root), "--seeds", "2", "--out", str(out), "--quiet"]) == 0
    for system in ("multiagent", "baseline"):
        s0, s1 = (read_trace(out / "traces" / f"soft_gripper.{system}.s{s}.jsonl") for s in (0, 1))
        h0, h1 = header(s0), header(s1)
        assert h0 is not None and h1 is not None
        assert (h0["seed"], h1["seed"], h0["system"]) == (0, 1, system)
        assert timed(s0) != timed(s1)  # the bodies differ, not only the headers
        persons = [[e.get("person") for e in timed(s) if e["event"] == "start"] for s in (s0, s1)]
        assert persons[0] != persons[1]


def test_one_seed_shows_no_spread_and_says_one_seed(
    corpus: Corpus, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 10: `--seeds 1` printed "± 0.00" everywhere and "1 seeds"."""
    root = _corpus_with(corpus.folder, tmp_path, ["soft_gripper"])
    out = tmp_path / "out"
    assert main(["experiment", str(root), "--seeds", "1", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "±" not in text and "1 seeds" not in text and "× 1 seed ×" in text
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "±" not in html.split("<table", 1)[1].split("</table>", 1)[0]
    assert "seeds 0," not in html and "seed 0," in html
    assert main(["experiment", str(root), "--seeds", "2", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "±" in text and "× 2 seeds ×" in text
