"""A scripted audience: tracked people from a TOML file, for tests and demos.

The file lists people, each with a track of timed head positions::

    [[person]]
    id = "p1"
    engaged = true                      # optional, default true
    track = [[0, 2.0, 0.5, 1.6], [10, 2.0, -0.5, 1.6]]   # [t, x, y, z], t in seconds

Times are the run clock's seconds (``play``: since the scenario started; ``tour``: since
the tour started). Between two samples the head moves linearly; before the first and
after the last sample the person is not tracked (absent: not looked at).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mentorguide._files import read_text_file
from mentorguide.errors import ProfileError
from mentorguide.protocols import PeopleSource, Person

__all__ = [
    "MAX_COORDINATE",
    "MAX_PEOPLE_BYTES",
    "ScriptedPeople",
    "ShiftedPeople",
    "Track",
    "load_people",
    "parse_people",
]

MAX_COORDINATE = 100.0
"""Head coordinates are bounded like scenario coordinates (SPEC §2): |x|, |y|, |z| ≤ 100 m."""

MAX_PEOPLE_BYTES = 16 * 1024 * 1024
"""A people file over 16 MB is refused before parsing (hours of samples fit well below)."""

_PERSON_KEYS = frozenset({"id", "engaged", "track"})


@dataclass(frozen=True, slots=True)
class Track:
    """One person's script: id, engagement and ``(t, x, y, z)`` samples in time order."""

    id: str
    engaged: bool
    samples: tuple[tuple[float, float, float, float], ...]

    def at(self, t: float) -> tuple[float, float, float] | None:
        """The head position at ``t`` (linear between samples), ``None`` outside the track."""
        s = self.samples
        if not s or t < s[0][0] or t > s[-1][0]:
            return None
        i = bisect_right([sample[0] for sample in s], t)
        if i >= len(s):
            return s[-1][1:]
        a, b = s[i - 1], s[i]
        if b[0] == a[0]:
            return b[1:]
        f = (t - a[0]) / (b[0] - a[0])
        return (a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]), a[3] + f * (b[3] - a[3]))


class ScriptedPeople:
    """A :class:`~mentorguide.protocols.PeopleSource` that plays scripted tracks."""

    def __init__(self, tracks: Sequence[Track], *, source: str = "<people>") -> None:
        self.tracks = tuple(tracks)
        self.source = source

    def people(self, t: float) -> list[Person]:
        out: list[Person] = []
        for track in self.tracks:
            head = track.at(t)
            if head is not None:
                out.append(Person(track.id, head, track.engaged))
        return out

    def __repr__(self) -> str:
        return f"ScriptedPeople({self.source!r}, {len(self.tracks)} people)"


def load_people(path: str | Path) -> ScriptedPeople:
    """Read a people file (see the module docstring); errors name the file and the key."""
    from mentorguide.profile.loader import parse_toml

    p = Path(path)
    hint = "TOML with [[person]] id, engaged, track = [[t, x, y, z], ...]; see docs/interaction.md"
    if not p.exists() and not p.is_symlink():
        raise ProfileError(f"{p}: file not found; give a people file ({hint})")
    text = read_text_file(
        p, what="people file", error=ProfileError, max_bytes=MAX_PEOPLE_BYTES, hint=hint
    )
    data = parse_toml(text, str(p))
    return parse_people(data, source=str(p))


def parse_people(data: Mapping[str, Any], *, source: str = "<people>") -> ScriptedPeople:
    """Validate the content of a people file (a TOML table) into a :class:`ScriptedPeople`."""
    unknown = sorted(set(data) - {"person"})
    if unknown:
        raise ProfileError(
            f"{source}: unknown key(s) {unknown}; a people file has only [[person]] tables"
        )
    persons = data.get("person", [])
    if not isinstance(persons, list) or not all(isinstance(x, dict) for x in persons):
        raise ProfileError(f"{source}: 'person' must be an array of tables ([[person]])")
    tracks: list[Track] = []
    seen: set[str] = set()
    for n, entry in enumerate(persons, start=1):
        where = f"{source}: person {n}"
        bad = sorted(set(entry) - _PERSON_KEYS)
        if bad:
            raise ProfileError(f"{where}: unknown key(s) {bad}; expected {sorted(_PERSON_KEYS)}")
        pid = entry.get("id")
        if not isinstance(pid, str) or not pid.strip():
            raise ProfileError(f"{where}: 'id' must be a non-empty string (got {pid!r})")
        where = f"{source}: person '{pid}'"
        if pid in seen:
            raise ProfileError(f"{where}: the id is used twice; give every person its own id")
        seen.add(pid)
        engaged = entry.get("engaged", True)
        if not isinstance(engaged, bool):
            raise ProfileError(f"{where}: 'engaged' must be true or false (got {engaged!r})")
        tracks.append(Track(pid, engaged, _samples(entry.get("track"), where)))
    return ScriptedPeople(tracks, source=source)


def _samples(raw: Any, where: str) -> tuple[tuple[float, float, float, float], ...]:
    if not isinstance(raw, list) or not raw:
        raise ProfileError(
            f"{where}: 'track' must be a non-empty list of [t, x, y, z] samples (got {raw!r})"
        )
    out: list[tuple[float, float, float, float]] = []
    for i, sample in enumerate(raw, start=1):
        at = f"{where}, track sample {i}"
        if (
            not isinstance(sample, list)
            or len(sample) != 4
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in sample)
        ):
            raise ProfileError(f"{at}: expected [t, x, y, z], four numbers (got {sample!r})")
        t, x, y, z = (float(v) for v in sample)
        if not all(math.isfinite(v) for v in (t, x, y, z)):
            raise ProfileError(f"{at}: every number must be finite (got {sample!r})")
        if t < 0:
            raise ProfileError(f"{at}: t must be >= 0 seconds (got {t:g})")
        if max(abs(x), abs(y), abs(z)) > MAX_COORDINATE:
            raise ProfileError(
                f"{at}: a coordinate is beyond {MAX_COORDINATE:g} m (got {sample!r}); "
                "positions are metres in the room frame"
            )
        if out and t <= out[-1][0]:
            raise ProfileError(
                f"{at}: times must increase (t = {t:g} after {out[-1][0]:g}); sort the samples"
            )
        out.append((t, x, y, z))
    return tuple(out)


class ShiftedPeople:
    """A people source seen on another clock: ``people(t)`` asks ``source`` at
    ``t - origin`` (a tour's scripted audience counts from the tour's start)."""

    def __init__(self, source: PeopleSource, origin: float) -> None:
        self.source = source
        self.origin = origin

    def people(self, t: float) -> Sequence[Person]:
        return self.source.people(t - self.origin)
