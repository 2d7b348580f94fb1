"""The scripted people file: interpolation, presence, and validation with clear errors."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mentorguide.audience import ScriptedPeople, Track, load_people, parse_people
from mentorguide.audience.scripted import MAX_PEOPLE_BYTES
from mentorguide.errors import ProfileError


def test_positions_are_interpolated_linearly_between_samples() -> None:
    track = Track("p1", True, ((0.0, 2.0, -1.0, 1.6), (10.0, 2.0, 1.0, 1.8)))
    assert track.at(0.0) == (2.0, -1.0, 1.6)
    assert track.at(5.0) == pytest.approx((2.0, 0.0, 1.7))
    assert track.at(10.0) == (2.0, 1.0, 1.8)


def test_a_person_is_absent_before_the_first_and_after_the_last_sample() -> None:
    people = ScriptedPeople([Track("p1", True, ((2.0, 1, 0, 1.6), (4.0, 1, 0, 1.6)))])
    assert people.people(1.99) == []
    assert [p.id for p in people.people(3.0)] == ["p1"]
    assert people.people(4.01) == []


def test_load_people_reads_a_file(tmp_path: Path) -> None:
    f = tmp_path / "people.toml"
    f.write_text(
        '[[person]]\nid = "p1"\ntrack = [[0, 2.0, 0.5, 1.6], [10, 2.0, -0.5, 1.6]]\n'
        '[[person]]\nid = "p2"\nengaged = false\ntrack = [[0, 3, 0, 1.7]]\n',
        encoding="utf-8",
    )
    people = load_people(f)
    now = people.people(0.0)
    assert [(p.id, p.engaged) for p in now] == [("p1", True), ("p2", False)]
    assert now[0].head == (2.0, 0.5, 1.6)


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("[[person]]\ntrack = [[0, 1, 1, 1]]\n", "'id' must be a non-empty string"),
        ('[[person]]\nid = "p"\n', "'track' must be a non-empty list"),
        ('[[person]]\nid = "p"\ntrack = [[0, 1, 1]]\n', "expected [t, x, y, z]"),
        ('[[person]]\nid = "p"\ntrack = [[1, 1, 1, 1], [0, 1, 1, 1]]\n', "times must increase"),
        ('[[person]]\nid = "p"\ntrack = [[0, 1000, 1, 1]]\n', "beyond 100 m"),
        ('[[person]]\nid = "p"\ntrack = [[-1, 1, 1, 1]]\n', "t must be >= 0"),
        ('[[person]]\nid = "p"\nengaged = "yes"\ntrack = [[0, 1, 1, 1]]\n', "true or false"),
        ('[[person]]\nid = "p"\ntrak = [[0, 1, 1, 1]]\n', "unknown key(s) ['trak']"),
        (
            '[[person]]\nid = "p"\ntrack = [[0,1,1,1]]\n[[person]]\nid = "p"\ntrack = [[0,1,1,1]]\n',
            "used twice",
        ),
        ("[[people]]\nid = 1\n", "unknown key(s) ['people']"),
        ("person = 3\n", "array of tables"),
        ('[[person]]\nid = "p"\ntrack = [[0, nan, 1, 1]]\n', "finite"),
    ],
)
def test_a_bad_people_file_is_refused_naming_the_file_and_the_problem(
    tmp_path: Path, content: str, expected: str
) -> None:
    f = tmp_path / "people.toml"
    f.write_text(content, encoding="utf-8")
    with pytest.raises(ProfileError) as info:
        load_people(f)
    assert str(f) in str(info.value)
    assert expected in str(info.value)


def test_missing_and_malformed_files_say_what_to_give(tmp_path: Path) -> None:
    with pytest.raises(ProfileError, match="file not found; give a people file"):
        load_people(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[person]\n", encoding="utf-8")
    with pytest.raises(ProfileError, match="not valid TOML"):
        load_people(bad)


@given(
    st.lists(st.floats(0, 100, allow_nan=False), min_size=2, max_size=6, unique=True),
    st.floats(0, 100, allow_nan=False),
)
def test_an_interpolated_head_stays_between_its_neighbouring_samples(
    times: list[float], t: float
) -> None:
    times.sort()
    samples = [[tt, float(i), -float(i), 1.5] for i, tt in enumerate(times)]
    people = parse_people({"person": [{"id": "p", "track": samples}]})
    now = people.people(t)
    if t < times[0] or t > times[-1]:
        assert now == []
    else:
        (person,) = now
        assert 0.0 <= person.head[0] <= len(times) - 1
        assert person.head[0] == pytest.approx(-person.head[1])


@pytest.mark.timeout(20)
def test_a_people_path_that_is_no_file_is_refused_without_opening_it(tmp_path: Path) -> None:
    """``--people /dev/zero`` read forever and a FIFO blocked the run (not even SIGTERM
    ended it); a folder said only 'is a directory'. Each is named before anything opens."""
    fifo = tmp_path / "people.fifo"
    os.mkfifo(fifo)
    for path, what in ((fifo, "named pipe"), (Path("/dev/zero"), "a device"), (tmp_path, "folder")):
        with pytest.raises(ProfileError) as info:
            load_people(path)
        assert str(path) in str(info.value) and what in str(info.value)
        assert "give a people file" in str(info.value)


def test_deeply_nested_people_file_is_a_profile_error(tmp_path: Path) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text('[[person]]\nid = "p"\ntrack = ' + "[" * 5000 + "]" * 5000, encoding="utf-8")
    with pytest.raises(ProfileError, match="nested too deeply"):
        load_people(deep)
    huge = tmp_path / "huge.toml"
    huge.write_bytes(b"#" * (MAX_PEOPLE_BYTES + 1))
    with pytest.raises(ProfileError, match="over the limit"):
        load_people(huge)
