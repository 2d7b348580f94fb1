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


def test_bundled_copy_matches_shared(corpus: Corpus) -> None:
    bundled = load_corpus(bundled_corpus_path())
    assert [e.id for e in bundled.exhibits] == [e.id for e in corpus.exhibits]
    for a, b in zip(bundled.exhibits, corpus.exhibits, strict=True):
        assert a.scenario == b.scenario and a.baseline == b.baseline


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
