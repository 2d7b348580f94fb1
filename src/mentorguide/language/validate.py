"""Validation of one tag against the language, a robot profile and a tour (SPEC §2).

:class:`Validator` turns a :class:`~mentorguide.language.transform.RawTag` into a typed
action plus *notes* (repairs, each a warning that says what changed) or into an error
(the tag is dropped). Without a profile only the language is checked (types, param
counts, numbers); with a profile, agent and action names are checked against its
catalog and near misses repaired; with a tour, exhibit ids too.

Results depend only on the tag text, the profile and the tour, so they are cached per
validator: LLM scenarios repeat the same few dozen tags.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from mentorguide.language.actions import (
    ANGLE_MAX_DEG,
    COORD_MAX_M,
    PAUSE_MAX_S,
    TAG_TYPES,
    TIMES_MAX,
    Action,
    format_number,
)
from mentorguide.language.diagnostics import shorten as _q
from mentorguide.language.repair import nearest, normalize_name
from mentorguide.language.transform import RawTag, build_model
from mentorguide.profile.model import Profile
from mentorguide.tour import Tour

__all__ = ["Note", "Outcome", "Validator", "validator_for"]

TYPE_SYNONYMS: dict[str, str] = {
    "animation": "anim",
    "gesture": "anim",
    "emotion": "facial",
    "face": "facial",
    "expression": "facial",
    "exhibit": "exh",
    "gaze": "look",
    "look_at": "look",
    "rotate": "turn",
    "brow": "brows",
    "eye": "eyes",
    "wait": "pause",
    "silence": "pause",
}
"""Tag types an LLM writes for real ones."""

_ID = re.compile(r"[a-z0-9_][a-z0-9_\-.]*")
_AGENT_ID = re.compile(r"[a-z_][a-z0-9_]*")


@dataclass(frozen=True, slots=True)
class Note:
    """One repair or finding inside a tag; ``param`` is the param index or -1 (the type)."""

    code: str
    message: str
    param: int = -1
    fix: str | None = None


@dataclass(frozen=True, slots=True)
class Outcome:
    """What became of one tag: an action and its repair notes, or an error note."""

    action: Action | None
    notes: tuple[Note, ...]
    error: Note | None = None


class _Drop(Exception):
    def __init__(self, code: str, message: str, param: int = -1, fix: str | None = None) -> None:
        super().__init__(message)
        self.note = Note(code, message, param, fix)


class Validator:
    """Checks and repairs tags for one (profile, tour) pair; see the module docstring."""

    _CACHE_LIMIT = 4096

    def __init__(self, profile: Profile | None = None, tour: Tour | None = None) -> None:
        self.profile = profile
        self.tour = tour
        self.caching = True
        """Cache outcomes by tag text (off only to measure the cost of validation)."""
        self._cache: dict[RawTag, Outcome] = {}
        self.readings: dict[str, object] = {}
        """Cache of the parser: tag text → its reading (owned by the parser)."""
        self._agents: tuple[str, ...] = profile.pose_agents if profile else ()
        self._synonyms: Mapping[str, str] = profile.synonyms if profile else {}
        self._poses: dict[str, tuple[str, ...]] = {}
        self._anims: dict[str, tuple[str, ...]] = {}
        if profile is not None:
            for name in self._agents:
                spec = profile.agent_map[name]
                self._poses[name] = spec.poses
                self._anims[name] = tuple(spec.animations)
        self._values: dict[str, tuple[str, ...]] = {}
        if profile is not None:
            for t in ("facial", "brows", "eyes"):
                spec_t = profile.tags.get(t)
                if spec_t is not None and spec_t.values:
                    self._values[t] = spec_t.values
        self._exhibits: tuple[str, ...] | None = tour.exhibit_ids if tour is not None else None

    # ------------------------------------------------------------------ entry point

    def validate(self, raw: RawTag) -> Outcome:
        """The outcome for one raw tag (cached: the same text gives the same outcome)."""
        cache = self.caching
        if cache:
            hit = self._cache.get(raw)
            if hit is not None:
                return hit
        notes: list[Note] = []
        try:
            action = self._validate(raw, notes)
            outcome = Outcome(action, tuple(notes))
        except _Drop as drop:
            outcome = Outcome(None, tuple(notes), drop.note)
        if cache and len(self._cache) < self._CACHE_LIMIT:
            self._cache[raw] = outcome
        return outcome

    def _validate(self, raw: RawTag, notes: list[Note]) -> Action:
        type_ = self._type(raw.type, notes)
        params = list(raw.params)
        if type_ == "pose":
            return self._pose_or_anim("pose", params, notes)
        if type_ == "anim":
            return self._pose_or_anim("anim", params, notes)
        self._arity(type_, params, 1, notes)
        value = params[0]
        if type_ in ("facial", "brows", "eyes"):
            field = {"facial": "emotion", "brows": "position", "eyes": "tint"}[type_]
            name = self._catalog_name(type_, value, self._values.get(type_), 0, notes)
            return self._build(type_, {field: name})
        if type_ == "look":
            return self._build("look", {"target": self._target("look", value, notes)})
        if type_ == "turn":
            return self._build("turn", {"target": self._target("turn", value, notes)})
        if type_ == "exh":
            return self._build("exh", {"exhibit": self._exhibit(value, 0, notes)})
        seconds = self._number(value, 0, "pause seconds", notes)
        if seconds < 0:
            raise _Drop("out-of-range", f"a pause cannot be negative (got {_q(value)})", 0)
        if seconds > PAUSE_MAX_S:
            raise _Drop(
                "out-of-range",
                f"a pause is at most {PAUSE_MAX_S:g} s (got {_q(value)})",
                0,
                f"<pause:{PAUSE_MAX_S:g}>",
            )
        canonical = format_number(seconds)
        seconds = float(canonical)  # what the tag renders as, so render() round-trips
        if seconds <= 0:
            raise _Drop("out-of-range", f"a pause must be longer than 0 s (got {_q(value)})", 0)
        self._renumbered(value, canonical, 0, notes)
        return self._build("pause", {"seconds": seconds})

    # ------------------------------------------------------------------ pieces

    def _type(self, written: str, notes: list[Note]) -> str:
        t = written.lower()
        if t in TAG_TYPES:
            return t
        if t in TYPE_SYNONYMS:
            new = TYPE_SYNONYMS[t]
            notes.append(Note("synonym", f"tag type '{_q(written)}' read as '{new}'"))
            return new
        hit = nearest(t, TAG_TYPES)
        if hit is None:
            raise _Drop(
                "unknown-type",
                f"unknown tag type '{_q(written)}'; the types are {', '.join(TAG_TYPES)}",
            )
        notes.append(Note("near-miss", f"tag type '{_q(written)}' read as '{hit[0]}'"))
        return hit[0]

    def _arity(self, type_: str, params: list[str], n: int, notes: list[Note]) -> None:
        if len(params) < n or any(not p for p in params[:n]):
            raise _Drop(
                "missing-param",
                f"<{type_}:...> needs {n} parameter{'s' if n > 1 else ''} "
                f"(got {len([p for p in params if p])})",
            )
        if len(params) > n:
            extra = ";".join(params[n:])
            notes.append(Note("extra-param", f"extra parameters '{_q(extra)}' ignored", n))
            del params[n:]

    def _pose_or_anim(self, type_: str, params: list[str], notes: list[Note]) -> Action:
        if len(params) < 2 or not params[0] or not params[1]:
            usage = "<pose:AGENT;NAME>" if type_ == "pose" else "<anim:AGENT;NAME;TIMES>"
            raise _Drop("missing-param", f"{usage} needs an agent and a name")
        agent = self._agent(params[0], notes)
        name = params[1] if _AGENT_ID.fullmatch(params[1]) else normalize_name(params[1])
        poses = self._poses.get(agent)
        anims = self._anims.get(agent)
        if self.profile is not None and poses is not None and anims is not None:
            own, other = (poses, anims) if type_ == "pose" else (anims, poses)
            if name not in own and name in other:
                new_type = "anim" if type_ == "pose" else "pose"
                notes.append(
                    Note("type-swap", f"'{name}' is a {new_type} of '{agent}', not a {type_}", 1)
                )
                type_ = new_type
            else:
                kind = "pose" if type_ == "pose" else "animation"
                try:
                    name = self._catalog_name(f"{agent} {kind}", params[1], own, 1, notes)
                except _Drop as drop:
                    reps = params[2] if len(params) > 2 and params[2].isdigit() else "1"
                    raise self._elsewhere(drop, name, reps) from None
        elif not _AGENT_ID.fullmatch(name):
            raise _Drop("bad-param", f"'{_q(params[1])}' is not a name", 1)
        if type_ == "pose":
            if len(params) > 2:
                extra = ";".join(params[2:])
                notes.append(Note("extra-param", f"extra parameters '{_q(extra)}' ignored", 2))
            return self._build("pose", {"agent": agent, "name": name})
        times = 1
        if len(params) < 3 or not params[2]:
            notes.append(Note("default-param", "repetitions not given, using 1", 2))
        else:
            value = self._number(params[2], 2, "repetitions", notes)
            if abs(value) > 1e6:  # out of range whatever it is; int() of 1e308 is 309 digits
                raise _Drop(
                    "out-of-range",
                    f"repetitions must be 1..{TIMES_MAX} (got {_q(params[2])})",
                    2,
                    f"<anim:{agent};{name};{TIMES_MAX if value > 0 else 1}>",
                )
            if value != int(value):
                raise _Drop(
                    "bad-param", f"repetitions must be a whole number (got {_q(params[2])})", 2
                )
            times = int(value)
            self._renumbered(params[2], str(times), 2, notes)
            if not 1 <= times <= TIMES_MAX:
                clamped = min(TIMES_MAX, max(1, times))
                raise _Drop(
                    "out-of-range",
                    f"repetitions must be 1..{TIMES_MAX} (got {_q(params[2])})",
                    2,
                    f"<anim:{agent};{name};{clamped}>",
                )
            if len(params) > 3:
                extra = ";".join(params[3:])
                notes.append(Note("extra-param", f"extra parameters '{_q(extra)}' ignored", 3))
        return self._build("anim", {"agent": agent, "name": name, "times": times})

    def _elsewhere(self, drop: _Drop, name: str, reps: str) -> _Drop:
        """Add to an unknown-name error which agents do have that pose or animation."""
        owners = [a for a in self._agents if name in self._poses[a] or name in self._anims[a]]
        if not owners:
            return drop
        note = drop.note
        hint = f" ('{name}' belongs to {', '.join(owners)})"
        kind = "pose" if name in self._poses[owners[0]] else "anim"
        fix = (
            f"<pose:{owners[0]};{name}>" if kind == "pose" else f"<anim:{owners[0]};{name};{reps}>"
        )
        return _Drop(note.code, note.message.split("; known:")[0] + hint, note.param, fix)

    def _agent(self, written: str, notes: list[Note]) -> str:
        if written in self._agents:
            return written
        name = normalize_name(written)
        if self.profile is None:
            if not _AGENT_ID.fullmatch(name):
                raise _Drop("bad-param", f"'{_q(written)}' is not an agent name", 0)
            return name
        if name in self._agents:
            return name
        hit = nearest(name, self._agents, self._synonyms)
        if hit is None:
            raise _Drop(
                "unknown-agent",
                f"unknown agent '{_q(written)}'; {self.profile.name} has {', '.join(self._agents)}",
                0,
            )
        how = "a synonym of" if hit[1] == "synonym" else "read as"
        notes.append(Note(hit[1], f"agent '{_q(written)}' is {how} '{hit[0]}'", 0))
        return hit[0]

    def _catalog_name(
        self,
        what: str,
        written: str,
        catalog: Sequence[str] | None,
        index: int,
        notes: list[Note],
    ) -> str:
        if catalog is not None and written in catalog:
            return written
        name = normalize_name(written)
        if catalog is None:
            if not _AGENT_ID.fullmatch(name):
                raise _Drop("bad-param", f"'{_q(written)}' is not a name", index)
            return name
        if name in catalog:
            return name
        hit = nearest(name, catalog)
        if hit is None:
            raise _Drop(
                "unknown-name",
                f"unknown {what} '{_q(written)}'; known: {', '.join(catalog)}",
                index,
            )
        notes.append(Note("near-miss", f"{what} '{_q(written)}' read as '{hit[0]}'", index))
        return hit[0]

    def _number(self, written: str, index: int, what: str, notes: list[Note]) -> float:
        text = written.replace(" ", "")
        try:
            value = float(text)
        except ValueError:
            raise _Drop(
                "bad-param", f"{what} must be a number (got '{_q(written)}')", index
            ) from None
        if not math.isfinite(value):
            raise _Drop("bad-param", f"{what} must be a finite number (got '{_q(written)}')", index)
        return value

    def _renumbered(self, written: str, canonical: str, index: int, notes: list[Note]) -> None:
        """Note a number written otherwise than its canonical text (``0.50`` → ``0.5``)."""
        plain = "".join(written.split())
        if plain != canonical:
            notes.append(Note("number-format", f"'{_q(plain)}' written as '{canonical}'", index))

    def _exhibit(self, written: str, index: int, notes: list[Note]) -> str:
        name = normalize_name(written)
        if self._exhibits is None:
            if not _ID.fullmatch(name):
                raise _Drop("bad-param", f"'{_q(written)}' is not an exhibit id", index)
            return name
        if name in self._exhibits:
            return name
        hit = nearest(name, self._exhibits)
        if hit is None:
            tour = self.tour.name if self.tour is not None else "the tour"
            raise _Drop(
                "unknown-exhibit",
                f"exhibit '{_q(written)}' is not in {tour!r}; it has {', '.join(self._exhibits)}",
                index,
            )
        notes.append(Note("near-miss", f"exhibit '{_q(written)}' read as '{hit[0]}'", index))
        return hit[0]

    def _target(self, type_: str, written: str, notes: list[Note]) -> str:
        keywords = ("audience", "listener") if type_ == "look" else ("audience",)
        name = normalize_name(written)
        if name in keywords:
            return name
        if type_ == "look" and "," in written:
            parts = written.split(",")
            if len(parts) != 3:
                raise _Drop(
                    "bad-param", f"a look point is x,y,z in metres (got '{_q(written)}')", 0
                )
            xyz = [self._number(p, 0, "a look coordinate", notes) for p in parts]
            if any(abs(v) > COORD_MAX_M for v in xyz):
                raise _Drop(
                    "out-of-range",
                    f"a look point is within {COORD_MAX_M:g} m of the room's origin in x, y "
                    f"and z (got '{_q(written)}')",
                    0,
                )
            point = ",".join(format_number(v) for v in xyz)
            self._renumbered(written, point, 0, notes)
            return point
        if type_ == "turn":
            if name == "listener":
                raise _Drop(
                    "bad-param",
                    "the torso turns to the audience, an exhibit or an angle, not to one "
                    "listener (use <turn:audience> or <look:listener>)",
                    0,
                    "<look:listener>",
                )
            try:
                angle = float(written.replace(" ", ""))
            except ValueError:
                pass
            else:
                if not math.isfinite(angle):
                    raise _Drop(
                        "bad-param", f"a turn angle must be finite (got '{_q(written)}')", 0
                    )
                if abs(angle) > ANGLE_MAX_DEG:
                    raise _Drop(
                        "out-of-range",
                        f"a turn angle is -{ANGLE_MAX_DEG:g}..{ANGLE_MAX_DEG:g} degrees "
                        f"(got '{_q(written)}')",
                        0,
                    )
                degrees = format_number(angle)
                self._renumbered(written, degrees, 0, notes)
                return degrees
        if self._exhibits is not None and name in self._exhibits:
            return name
        hit = nearest(name, keywords)
        if hit is not None:
            notes.append(Note("near-miss", f"{type_} target '{_q(written)}' read as '{hit[0]}'", 0))
            return hit[0]
        if self._exhibits is None:
            if not _ID.fullmatch(name):
                raise _Drop("bad-param", f"'{_q(written)}' is not a {type_} target", 0)
            return name
        hit = nearest(name, self._exhibits)
        if hit is None:
            what = "audience, listener, x,y,z" if type_ == "look" else "audience, an angle"
            raise _Drop(
                "unknown-exhibit",
                f"{type_} target '{_q(written)}' is neither {what} nor an exhibit of the tour "
                f"({', '.join(self._exhibits)})",
                0,
            )
        notes.append(Note("near-miss", f"exhibit '{_q(written)}' read as '{hit[0]}'", 0))
        return hit[0]

    def _build(self, type_: str, fields: dict[str, object]) -> Action:
        built = build_model(type_, fields)
        if isinstance(built, str):
            raise _Drop("bad-param", f"<{type_}:...>: {built}")
        return built


_VALIDATORS: dict[tuple[int, int], Validator] = {}


def validator_for(profile: Profile | None, tour: Tour | None) -> Validator:
    """A cached :class:`Validator` for this profile and tour (by identity)."""
    key = (id(profile), id(tour))
    v = _VALIDATORS.get(key)
    if v is None or v.profile is not profile or v.tour is not tour:
        if len(_VALIDATORS) >= 16:
            _VALIDATORS.clear()
        v = Validator(profile, tour)
        _VALIDATORS[key] = v
    return v
