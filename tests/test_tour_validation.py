"""Tours and corpora refuse non-finite positions, duplicate and non-identifier ids (issue 10)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.errors import ProfileError
from mentorguide.language import parse
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus, load_tour

GOOD = """
name = "t"
robot_start = [0.0, 0.0, 0.0]
audience = [[2.0, 0.0, 1.6]]

[[exhibit]]
id = "soft_gripper"
position = [1.0, -1.0, 1.0]
"""


def _tour(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "tour.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("position = [1.0, -1.0, 1.0]", "position = [nan, -1.0, 1.0]", "exhibit.0.position"),
        ("position = [1.0, -1.0, 1.0]", "position = [inf, -1.0, 1.0]", "exhibit.0.position"),
        ("position = [1.0, -1.0, 1.0]", "position = [1e300, 0.0, 1.0]", "exhibit.0.position"),
        ("audience = [[2.0, 0.0, 1.6]]", "audience = [[nan, 0.0, 1.6]]", "audience"),
        ("robot_start = [0.0, 0.0, 0.0]", "robot_start = [0.0, -inf, 0.0]", "robot_start"),
        # a stand or base speed like these hung tour --fast (the base drove for ever)
        (
            "position = [1.0, -1.0, 1.0]",
            "position = [1.0, -1.0, 1.0]\nstand = [1e308, 0.0, 0.0]",
            "exhibit.0.stand",
        ),
        (
            "position = [1.0, -1.0, 1.0]",
            "position = [1.0, -1.0, 1.0]\nstand = [1.0, 0.0, nan]",
            "exhibit.0.stand",
        ),
        (
            "audience = [[2.0, 0.0, 1.6]]",
            "audience = [[2.0, 0.0, 1.6]]\nbase_speed = 1e-300",
            "base_speed",
        ),
        (
            "audience = [[2.0, 0.0, 1.6]]",
            "audience = [[2.0, 0.0, 1.6]]\nbase_turn_rate = 1e-300",
            "base_turn_rate",
        ),
    ],
)
def test_non_finite_positions_are_refused(tmp_path: Path, old: str, new: str, key: str) -> None:
    # was: loaded, and the actuator was sent turn:nan
    path = _tour(tmp_path, GOOD.replace(old, new))
    with pytest.raises(ProfileError, match=rf"{path}: key '{key}"):
        load_tour(path)


def test_duplicate_exhibit_ids_are_refused(tmp_path: Path) -> None:
    path = _tour(tmp_path, GOOD + '\n[[exhibit]]\nid = "soft_gripper"\nposition = [2, 2, 1]\n')
    with pytest.raises(ProfileError, match="'soft_gripper' is given twice"):
        load_tour(path)


@pytest.mark.parametrize(
    ("written", "fix"),
    [
        ("XSS", "xss"),
        ("Soft_Gripper", "soft_gripper"),
        ("../../../escaped_soft", "escaped_soft"),
        ("soft-gripper", "soft_gripper"),
        ("a b", "a_b"),
        ("", "exhibit"),
    ],
)
def test_ids_that_are_not_lower_snake_case_are_refused_with_the_fix(
    tmp_path: Path, written: str, fix: str
) -> None:
    # was: <exh:XSS> dropped as "not in tour; it has ... XSS" (tags are read in lower case)
    path = _tour(tmp_path, GOOD.replace('id = "soft_gripper"', f'id = "{written}"'))
    with pytest.raises(ProfileError, match="not lower_snake_case") as info:
        load_tour(path)
    assert f"write '{fix}'" in str(info.value)


def test_a_valid_id_can_be_referenced_by_a_tag(tmp_path: Path) -> None:
    tour = load_tour(_tour(tmp_path, GOOD.replace("soft_gripper", "3d_printer_2")))
    s = parse("Look <exh:3D_Printer_2> here.", load_profile("mentor1"), tour)
    assert [t.canonical for t in s.tags] == ["<exh:3d_printer_2>"]


def _corpus_copy(tmp_path: Path) -> Path:
    root = tmp_path / "corpus"
    shutil.copytree(bundled_corpus_path(), root)
    return root


def test_a_traversing_id_in_a_corpus_is_refused_and_experiment_writes_nothing_outside(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # was: experiment --out trav/a/b/out wrote traces outside --out
    root = _corpus_copy(tmp_path)
    meta = root / "soft_gripper" / "meta.toml"
    meta.write_text(
        meta.read_text(encoding="utf-8").replace(
            'id = "soft_gripper"', 'id = "../../../escaped_soft"'
        ),
        encoding="utf-8",
    )
    with pytest.raises(ProfileError, match=rf"{meta}: key 'id'.*not lower_snake_case"):
        load_corpus(root)
    out = tmp_path / "trav" / "a" / "b" / "out"
    before = sorted(p for p in tmp_path.rglob("*") if "corpus" not in p.parts)
    assert main(["experiment", str(root), "--seeds", "1", "--out", str(out), "--quiet"]) == 2
    assert "not lower_snake_case" in capsys.readouterr().err
    after = sorted(p for p in tmp_path.rglob("*") if "corpus" not in p.parts)
    assert after == before and not list(tmp_path.rglob("escaped_soft*"))


def test_two_exhibit_folders_with_one_id_are_refused(tmp_path: Path) -> None:
    root = _corpus_copy(tmp_path)
    shutil.copytree(root / "soft_gripper", root / "soft_gripper_copy")
    with pytest.raises(ProfileError, match="exhibit id 'soft_gripper' is given by"):
        load_corpus(root)


def test_a_non_utf8_description_names_its_file(tmp_path: Path) -> None:
    root = _corpus_copy(tmp_path)
    bad = root / "soft_gripper" / "description.txt"
    bad.write_bytes(b"caf\xe9")
    with pytest.raises(ProfileError, match=rf"{bad}: not UTF-8 text"):
        load_corpus(root)


def test_the_bundled_corpus_still_loads() -> None:
    corpus = load_corpus(bundled_corpus_path())
    assert len(corpus.exhibits) == len(corpus.tour.exhibits) == 6


def test_deep_toml_arrays_in_a_tour_are_a_clear_error(tmp_path: Path) -> None:
    # was: a RecursionError traceback from tomllib
    path = _tour(tmp_path, GOOD + "deep = " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(ProfileError, match=rf"{path}: .*nested too deeply"):
        load_tour(path)
