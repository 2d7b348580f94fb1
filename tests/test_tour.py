"""Tours and corpora load into typed models; bad files name the file and the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mentorguide.errors import ProfileError
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus, load_tour


def test_corpus_loads_in_visiting_order(corpus: Corpus) -> None:
    assert [e.id for e in corpus.exhibits] == list(corpus.tour.exhibit_ids)
    assert len(corpus.tour.audience) == 6
    ex = corpus.get("exoskeleton")
    assert ex.exhibit.language == "ru" and ex.generation.language == "ru"
    assert ex.generation.length == 1200 and ex.generation.style == "formal"
    assert ex.scenario and "экзоскелет" in ex.scenario
    quad = corpus.get("quadruped_robot")
    assert quad.expected is not None and len(quad.expected.mistakes) == 3


def test_geometry_helpers(corpus: Corpus) -> None:
    tour = corpus.tour
    cx, _cy, _ = tour.audience_centre
    assert math.isclose(cx, sum(p[0] for p in tour.audience) / 6)
    assert tour.bearing_deg((0.0, 1.0, 0.0)) == pytest.approx(90.0)  # +y is the robot's left
    assert tour.bearing_deg((1.0, -1.0, 0.0)) == pytest.approx(-45.0)


def test_bundled_copy_matches_shared() -> None:
    # The demo plays the bundled copy; the shared corpus is the reference it was copied
    # from. Compared file by file (the bundled tour.toml may add stands, intro, outro).
    from .conftest import SHARED_CORPUS

    if not (SHARED_CORPUS / "tour.toml").is_file():
        pytest.skip(f"no shared corpus at {SHARED_CORPUS} to compare the bundled copy with")
    bundled_root = bundled_corpus_path()
    assert bundled_root.resolve() != SHARED_CORPUS.resolve()
    bundled, shared = load_corpus(bundled_root), load_corpus(SHARED_CORPUS)
    assert [e.id for e in bundled.exhibits] == [e.id for e in shared.exhibits]
    compared = 0
    for source in sorted(SHARED_CORPUS.glob("*/*")):
        copy = bundled_root / source.relative_to(SHARED_CORPUS)
        assert copy.is_file(), f"{copy} is missing from the bundled corpus"
        assert copy.read_bytes() == source.read_bytes(), f"{copy} differs from {source}"
        compared += 1
    assert compared >= 5 * len(shared.exhibits)


def test_bad_tour_names_key(tmp_path: Path) -> None:
    f = tmp_path / "tour.toml"
    f.write_text('name = "x"\naudience = [[1.0, 2.0]]\n', encoding="utf-8")
    with pytest.raises(ProfileError, match=r"tour.toml: key 'audience.0"):
        load_tour(f)
    with pytest.raises(ProfileError, match="not a corpus"):
        load_corpus(tmp_path / "missing")


def test_a_misspelt_key_is_named_with_the_likely_fix(tmp_path: Path) -> None:
    f = tmp_path / "tour.toml"
    f.write_text('[[exhibit]]\nid = "a"\npostion = [1.0, 2.0, 0.0]\n', encoding="utf-8")
    with pytest.raises(
        ProfileError, match=r"unknown key 'exhibit.0.postion'; did you mean 'position'\?"
    ):
        load_tour(f)
    f.write_text("audiance = [[2.0, 0.0, 1.6]]\n", encoding="utf-8")
    with pytest.raises(ProfileError, match=r"unknown key 'audiance'; did you mean 'audience'\?"):
        load_tour(f)
    with pytest.raises(ProfileError, match=r"file not found; give the path of a TOML file"):
        load_tour(tmp_path / "missing.toml")


# --------------------------------------------------------------------------- SPEC §10


def test_old_tour_files_load_unchanged_with_tour_defaults(corpus: Corpus) -> None:
    tour = corpus.tour  # the shared corpus: no stands, no intro
    assert tour.intro is None and tour.outro is None
    assert (tour.base_speed, tour.base_turn_rate, tour.recover_timeout) == (0.4, 45.0, 30.0)
    assert all(e.stand is None and e.audience is None for e in tour.exhibits)
    assert tour.start_pose.as_list() == [0.0, 0.0, 0.0]


def test_bundled_tour_has_stands_intro_and_outro() -> None:
    tour = load_tour(bundled_corpus_path() / "tour.toml")
    assert tour.intro is not None and tour.intro.text and "welcome" in tour.intro.text
    assert tour.outro is not None and tour.outro.text and "Goodbye" in tour.outro.text
    assert all(e.stand is not None for e in tour.exhibits)


def test_intro_text_or_file_and_a_missing_file_is_named(tmp_path: Path) -> None:
    f = tmp_path / "tour.toml"
    (tmp_path / "hi.txt").write_text("Hello <facial:joy> all.", encoding="utf-8")
    f.write_text('[intro]\nfile = "hi.txt"\n[outro]\ntext = "Bye."\n', encoding="utf-8")
    tour = load_tour(f)
    assert tour.intro is not None and tour.intro.text == "Hello <facial:joy> all."
    assert tour.outro is not None and tour.outro.text == "Bye."
    f.write_text('[intro]\nfile = "nope.txt"\n', encoding="utf-8")
    with pytest.raises(ProfileError, match=r"key 'intro.file': cannot read .*nope.txt"):
        load_tour(f)
    f.write_text("[intro]\n", encoding="utf-8")
    with pytest.raises(ProfileError, match=r"key 'intro'.*give text"):
        load_tour(f)
    f.write_text("base_speed = 0\n", encoding="utf-8")
    with pytest.raises(ProfileError, match=r"key 'base_speed'"):
        load_tour(f)


def test_the_audience_moves_rigidly_with_the_robot() -> None:
    from mentorguide.tour import RobotPose, Tour

    tour = Tour(audience=((2.0, 0.0, 1.6), (2.0, 1.0, 1.5)))
    moved = tour.audience_at(RobotPose(x=5.0, y=-1.0, heading=90.0))
    assert moved[0] == pytest.approx((5.0, 1.0, 1.6))  # 2 m in front of the robot, now +y
    assert moved[1] == pytest.approx((4.0, 1.0, 1.5))  # its left is now -x
    seen = tour.seen_from(RobotPose(x=5.0, y=-1.0, heading=90.0))
    assert seen.bearing_deg(seen.audience_centre) == pytest.approx(
        tour.bearing_deg(tour.audience_centre)
    )
    # a point straight ahead of the turned robot has bearing 0; its left is +90
    assert seen.bearing_deg((5.0, 3.0, 0.0)) == pytest.approx(0.0)
    assert seen.bearing_deg((4.0, -1.0, 0.0)) == pytest.approx(90.0)


def test_an_exhibit_audience_replaces_the_moved_one(tmp_path: Path) -> None:
    f = tmp_path / "tour.toml"
    f.write_text(
        '[[exhibit]]\nid = "a"\nposition = [1.0, 1.0, 1.0]\nstand = [3.0, 0.0, 180.0]\n'
        "audience = [[1.0, 0.0, 1.6]]\n",
        encoding="utf-8",
    )
    tour = load_tour(f)
    ex = tour.exhibits[0]
    assert ex.stand_pose is not None and ex.stand_pose.heading == 180.0
    assert tour.seen_from(ex.stand_pose, ex).audience == ((1.0, 0.0, 1.6),)


def test_exhibit_geometry_comes_from_the_current_pose() -> None:
    from mentorguide.control.commands import exhibit_plan
    from mentorguide.profile import load_profile
    from mentorguide.tour import RobotPose

    prof = load_profile("mentor1")
    tour = load_tour(bundled_corpus_path() / "tour.toml")
    # surgical_robot_model seen from the start: far away on the right
    heading0, arm0, _ = exhibit_plan(prof, tour, "surgical_robot_model")
    ex = tour.exhibit("surgical_robot_model")
    assert ex is not None and ex.stand_pose is not None
    seen = tour.seen_from(ex.stand_pose, ex)
    heading, arm, _ = exhibit_plan(prof, seen, "surgical_robot_model")
    assert arm == arm0 == "right_arm"
    audience, target = seen.bearing_deg(seen.audience_centre), seen.bearing_deg(ex.position)
    assert target == pytest.approx(-47.3, abs=0.1)  # from the stand, not from the start
    assert heading == pytest.approx((audience + target) / 2)
    # the same exhibit seen from a pose facing the other way is on the left
    behind = tour.seen_from(RobotPose(x=11.5, y=-2.0, heading=180.0))
    assert exhibit_plan(prof, behind, "surgical_robot_model")[1] == "left_arm"
    assert heading != pytest.approx(heading0)
