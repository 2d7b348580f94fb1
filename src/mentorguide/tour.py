"""Tours and corpora (SPEC §3): the room, the audience and the exhibits, as typed data.

A *tour file* (TOML) gives ``name``, ``robot_start``, ``audience`` (listener head
positions) and ``[[exhibit]]`` entries in visiting order; optionally (SPEC §10)
``[intro]``/``[outro]`` (``text`` or ``file``), per exhibit ``stand`` = [x, y, heading]
and ``audience``, ``base_speed``, ``base_turn_rate`` and ``recover_timeout``. A *corpus* is a folder with a
``tour.toml`` and one folder per exhibit (``description.txt``, ``meta.toml``,
``scenario.txt``, ``baseline.txt`` and, for test data, ``expected.toml``).
Room frame, metres: the robot starts at the origin facing +x, +y is its left, z is up.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from mentorguide._files import check_regular_file, decode_utf8
from mentorguide.errors import ProfileError

if TYPE_CHECKING:
    from mentorguide._corpus import (
        Corpus,
        CorpusExhibit,
        Expected,
        ExpectedMistake,
        GenerationParams,
    )

__all__ = [
    "EXHIBIT_ID",
    "MAX_ROOM_M",
    "Corpus",
    "CorpusExhibit",
    "Exhibit",
    "Expected",
    "ExpectedMistake",
    "GenerationParams",
    "RobotPose",
    "Tour",
    "TourSpeech",
    "Vec3",
    "bundled_corpus_path",
    "load_corpus",
    "load_tour",
]

MAX_ROOM_M = 1000.0
"""The largest |x|, |y|, |z| of a room-frame position in a tour (beyond a kilometre: a typo)."""

_Coord = Annotated[float, Field(ge=-MAX_ROOM_M, le=MAX_ROOM_M)]
_Heading = Annotated[float, Field(ge=-360.0, le=360.0)]
Vec3 = tuple[_Coord, _Coord, _Coord]
"""A room-frame point in metres: finite (no NaN, no inf) and within :data:`MAX_ROOM_M`."""

EXHIBIT_ID = re.compile(r"[a-z0-9][a-z0-9_]{0,63}")
"""An exhibit id: lower_snake_case (letters, digits, ``_``), at most 64 characters.

Tags are read in lower case (``<exh:XSS>`` means ``xss``), and an id names folders (the
corpus, the scenario store, ``experiment --out``), so an id that is not of this form is
refused where tours and corpora load: it could never be referenced, and ``../x`` would
write outside the output folder.
"""


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False, defer_build=True)


def _id_fix(value: str) -> str:
    fixed = re.sub(r"[^a-z0-9_]+", "_", value.strip().lower()).strip("_")
    return fixed[:64] or "exhibit"


class RobotPose(_Frozen):
    """Where the robot base is: ``x``, ``y`` (metres, room frame) and ``heading``
    (degrees, 0 = +x, positive = to the left)."""

    x: float = 0.0
    y: float = 0.0
    heading: float = 0.0

    def distance_to(self, other: RobotPose) -> float:
        return math.hypot(other.x - self.x, other.y - self.y)

    def as_list(self) -> list[float]:
        return [round(self.x, 6), round(self.y, 6), round(self.heading, 6)]


def _wrap(angle: float) -> float:
    a = math.fmod(angle, 360.0)
    if a <= -180.0:
        a += 360.0
    elif a > 180.0:
        a -= 360.0
    return a


class Exhibit(_Frozen):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    id: str
    title: str = ""
    language: str = "en"
    position: Vec3
    stand: tuple[_Coord, _Coord, _Heading] | None = None
    """Where the robot stands to present it: [x, y, heading_deg]; absent: where it is."""
    audience: tuple[Vec3, ...] | None = Field(default=None, min_length=1)
    """Listener heads while it is presented; absent: the tour's, moved with the robot."""

    @field_validator("id")
    @classmethod
    def _identifier(cls, value: str) -> str:
        if not EXHIBIT_ID.fullmatch(value):
            shown = value if len(value) <= 64 else value[:63] + "…"
            raise ValueError(
                f"exhibit id {shown!r} is not lower_snake_case (a-z, 0-9 and _, at most 64 "
                f"characters): tags are read in lower case and ids name folders; write "
                f"{_id_fix(value)!r}"
            )
        return value

    @property
    def stand_pose(self) -> RobotPose | None:
        if self.stand is None:
            return None
        return RobotPose(x=self.stand[0], y=self.stand[1], heading=self.stand[2])


class TourSpeech(_Frozen):
    """The tour's ``[intro]`` or ``[outro]``: a scenario (with tags) as ``text`` or in a
    ``file`` relative to the tour file (read at load time into ``text``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    text: str | None = None
    file: str | None = None
    language: str | None = None

    @model_validator(mode="after")
    def _one_of(self) -> TourSpeech:
        if self.text is None and self.file is None:
            raise ValueError('give text = "..." or file = "intro.txt"')
        return self


class Tour(_Frozen):
    """The room: where the robot starts, where the listeners stand, where exhibits are.

    Bearings (:meth:`bearing_deg`) are in the robot's frame, from ``robot_start`` and
    ``robot_heading``; :meth:`seen_from` gives the same room seen from another pose (the
    tour moves the robot between exhibits), with the audience moved along.
    """

    name: str = "tour"
    robot_start: Vec3 = (0.0, 0.0, 0.0)
    robot_heading: float = 0.0
    audience: tuple[Vec3, ...] = Field(default=((2.0, 0.0, 1.6),), min_length=1)
    exhibits: tuple[Exhibit, ...] = Field(default=(), alias="exhibit")
    intro: TourSpeech | None = None
    outro: TourSpeech | None = None
    # lower bounds: a base slower than this drove for hours of virtual time (tour --fast hung)
    base_speed: float = Field(default=0.4, ge=0.05, le=5.0)
    base_turn_rate: float = Field(default=45.0, ge=1.0, le=720.0)
    recover_timeout: float = Field(default=30.0, ge=0, le=3600.0)

    model_config = ConfigDict(
        frozen=True, extra="forbid", populate_by_name=True, allow_inf_nan=False
    )

    @model_validator(mode="after")
    def _unique_ids(self) -> Tour:
        seen: set[str] = set()
        for e in self.exhibits:
            if e.id in seen:
                raise ValueError(
                    f"exhibit id '{e.id}' is given twice; each [[exhibit]] needs its own id"
                )
            seen.add(e.id)
        return self

    @property
    def start_pose(self) -> RobotPose:
        return RobotPose(x=self.robot_start[0], y=self.robot_start[1], heading=self.robot_heading)

    def audience_at(self, pose: RobotPose, exhibit: Exhibit | None = None) -> tuple[Vec3, ...]:
        """The listeners while the robot is at ``pose``: the exhibit's own audience, or
        the tour's (given for ``start_pose``) moved rigidly with the robot."""
        if exhibit is not None and exhibit.audience is not None:
            return exhibit.audience
        start = self.start_pose
        turn = math.radians(pose.heading - start.heading)
        c, s = math.cos(turn), math.sin(turn)
        out = []
        for x, y, z in self.audience:
            dx, dy = x - start.x, y - start.y
            out.append((pose.x + c * dx - s * dy, pose.y + s * dx + c * dy, z))
        return tuple(out)

    def seen_from(self, pose: RobotPose, exhibit: Exhibit | None = None) -> Tour:
        """This tour as the controller sees it with the robot at ``pose`` (bearings from
        there, the audience where it stands then)."""
        return self.model_copy(
            update={
                "robot_start": (pose.x, pose.y, self.robot_start[2]),
                "robot_heading": pose.heading,
                "audience": self.audience_at(pose, exhibit),
            }
        )

    def exhibit(self, exhibit_id: str) -> Exhibit | None:
        for e in self.exhibits:
            if e.id == exhibit_id:
                return e
        return None

    @property
    def exhibit_ids(self) -> tuple[str, ...]:
        return tuple(e.id for e in self.exhibits)

    @property
    def audience_centre(self) -> Vec3:
        n = len(self.audience)
        return (
            sum(p[0] for p in self.audience) / n,
            sum(p[1] for p in self.audience) / n,
            sum(p[2] for p in self.audience) / n,
        )

    def bearing_deg(self, point: Vec3) -> float:
        """Direction from the robot to ``point`` in degrees, in the robot's frame (0 =
        straight ahead, positive = left; at the default start that is the room's +x)."""
        start = self.robot_start  # read once: a read off a pydantic model is not specialized
        bearing = math.degrees(math.atan2(point[1] - start[1], point[0] - start[0]))
        heading = self.robot_heading
        return bearing if heading == 0.0 else _wrap(bearing - heading)


_CORPUS_MODELS = ("Corpus", "CorpusExhibit", "Expected", "ExpectedMistake", "GenerationParams")
"""Built on first use, in :mod:`mentorguide._corpus`: a lint or a play never needs them
(their classes are 1.6 % of a lint)."""


def __getattr__(name: str) -> Any:
    if name in _CORPUS_MODELS:
        from mentorguide import _corpus

        value = getattr(_corpus, name)
        globals()[name] = value  # the next access is a plain attribute
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _read_toml(path: Path) -> dict[str, Any]:
    from mentorguide.profile.loader import parse_toml

    if not path.exists():
        raise ProfileError(
            f"{path}: file not found; give the path of a TOML file (the bundled tour is "
            f"{bundled_corpus_path() / 'tour.toml'}, its layout is in docs/profiles.md)"
        )
    check_regular_file(path, what="TOML file", error=ProfileError)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ProfileError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
    return parse_toml(decode_utf8(data, str(path), what="TOML file", error=ProfileError), str(path))


def _validate(model: type[_Frozen], data: dict[str, Any], path: Path) -> Any:
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        # A misspelt key shows up twice: as an unknown key and as a missing one. Name the
        # unknown key first, with the key it most likely means.
        unknown = [e for e in errors if e["type"] == "extra_forbidden"]
        first = unknown[0] if unknown else errors[0]
        key = ".".join(str(p) for p in first["loc"])
        if unknown:
            known = _fields_at(model, first["loc"][:-1])
            import difflib  # a misspelt key only

            guess = difflib.get_close_matches(str(first["loc"][-1]), known, n=1)
            hint = f"did you mean '{guess[0]}'?" if guess else f"known keys: {', '.join(known)}"
            raise ProfileError(f"{path}: unknown key '{key}'; {hint}") from exc
        shown = repr(first.get("input"))
        if len(shown) > 80:
            shown = shown[:79] + f"… ({len(shown)} characters)"
        raise ProfileError(f"{path}: key '{key}': {first['msg']} (got {shown})") from exc


def _fields_at(model: type[BaseModel], loc: tuple[int | str, ...]) -> list[str]:
    """The keys (aliases where set) of the model found at ``loc`` inside ``model``."""
    current: type[BaseModel] = model
    for part in loc:
        if isinstance(part, int):
            continue  # an index into a list: same model
        field = next((f for n, f in current.model_fields.items() if part in (n, f.alias)), None)
        if field is None:
            return []
        nested = [
            a
            for a in (field.annotation, *getattr(field.annotation, "__args__", ()))
            if isinstance(a, type) and issubclass(a, BaseModel)
        ]
        if not nested:
            return []
        current = nested[0]
    return [f.alias or n for n, f in current.model_fields.items()]


def load_tour(path: str | Path) -> Tour:
    """Load a tour file (TOML); an intro/outro ``file`` is read relative to it."""
    p = Path(path)
    tour: Tour = _validate(Tour, _read_toml(p), p)
    update: dict[str, TourSpeech] = {}
    for key in ("intro", "outro"):
        speech: TourSpeech | None = getattr(tour, key)
        if speech is not None and speech.text is None and speech.file is not None:
            f = p.parent / speech.file
            # a FIFO or a device named here is refused, never opened (it could block)
            if f.exists():
                check_regular_file(
                    f, what=f"scenario file for '{key}.file' of {p}", error=ProfileError
                )
            try:
                text = f.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise ProfileError(
                    f"{p}: key '{key}.file': cannot read {f} ({exc}); give a UTF-8 scenario "
                    f'file relative to the tour file, or write text = "..." instead'
                ) from exc
            update[key] = speech.model_copy(update={"text": text})
    return tour.model_copy(update=update) if update else tour


def load_corpus(folder: str | Path) -> Corpus:
    """Load a corpus folder: its ``tour.toml`` and one sub-folder per exhibit."""
    from mentorguide._corpus import Corpus, CorpusExhibit, Expected, GenerationParams

    root = Path(folder)
    if not (root / "tour.toml").is_file():
        raise ProfileError(
            f"{root}: not a corpus (no tour.toml); a corpus folder holds tour.toml and one folder per exhibit"
        )
    tour = load_tour(root / "tour.toml")
    items: list[CorpusExhibit] = []
    order = {e.id: i for i, e in enumerate(tour.exhibits)}
    for sub in sorted(d for d in root.iterdir() if d.is_dir() and (d / "meta.toml").is_file()):
        meta_path = sub / "meta.toml"
        meta = _read_toml(meta_path)
        gen = dict(meta.pop("generation", {}))
        gen.setdefault("language", meta.get("language", "en"))
        exhibit: Exhibit = _validate(Exhibit, meta, meta_path)
        expected = None
        if (sub / "expected.toml").is_file():
            expected = _validate(Expected, _read_toml(sub / "expected.toml"), sub / "expected.toml")

        def text(name: str, sub: Path = sub) -> str | None:
            f = sub / name
            if not f.is_file():
                return None
            return decode_utf8(f.read_bytes(), str(f), what="text file", error=ProfileError)

        items.append(
            CorpusExhibit(
                exhibit=exhibit,
                folder=sub,
                description=text("description.txt") or "",
                scenario=text("scenario.txt"),
                baseline=text("baseline.txt"),
                generation=_validate(GenerationParams, gen, meta_path),
                expected=expected,
            )
        )
    folders: dict[str, Path] = {}
    for item in items:
        if item.id in folders:
            raise ProfileError(
                f"corpus {root}: exhibit id '{item.id}' is given by {folders[item.id]} and by "
                f"{item.folder}; each exhibit folder's meta.toml needs its own id"
            )
        folders[item.id] = item.folder
    items.sort(key=lambda e: order.get(e.id, len(order)))
    return Corpus(folder=root, tour=tour, exhibits=tuple(items))


def bundled_corpus_path() -> Path:
    """The example corpus shipped with the package (a copy of the MENTOR-1 lab tour)."""
    return Path(__file__).with_name("data") / "corpus"  # importlib.resources: 1 % of a lint
