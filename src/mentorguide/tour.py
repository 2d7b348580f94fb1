"""Tours and corpora (SPEC §3): the room, the audience and the exhibits, as typed data.

A *tour file* (TOML) gives ``name``, ``robot_start``, ``audience`` (listener head
positions) and ``[[exhibit]]`` entries in visiting order. A *corpus* is a folder with a
``tour.toml`` and one folder per exhibit (``description.txt``, ``meta.toml``,
``scenario.txt``, ``baseline.txt`` and, for test data, ``expected.toml``).
Room frame, metres: the robot starts at the origin facing +x, +y is its left, z is up.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from mentorguide.errors import ProfileError

__all__ = [
    "Corpus",
    "CorpusExhibit",
    "Exhibit",
    "Expected",
    "ExpectedMistake",
    "GenerationParams",
    "Tour",
    "Vec3",
    "bundled_corpus_path",
    "load_corpus",
    "load_tour",
]

Vec3 = tuple[float, float, float]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="ignore")


class Exhibit(_Frozen):
    model_config = ConfigDict(frozen=True, extra="forbid")

    id: str
    title: str = ""
    language: str = "en"
    position: Vec3


class Tour(_Frozen):
    """The room: where the robot starts, where the listeners stand, where exhibits are."""

    name: str = "tour"
    robot_start: Vec3 = (0.0, 0.0, 0.0)
    audience: tuple[Vec3, ...] = Field(default=((2.0, 0.0, 1.6),), min_length=1)
    exhibits: tuple[Exhibit, ...] = Field(default=(), alias="exhibit")

    model_config = ConfigDict(frozen=True, extra="forbid", populate_by_name=True)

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
        """Heading from the robot to ``point`` in degrees (0 = +x, positive = left)."""
        dx = point[0] - self.robot_start[0]
        dy = point[1] - self.robot_start[1]
        return math.degrees(math.atan2(dy, dx))


class GenerationParams(_Frozen):
    """The paper's generation parameters for one exhibit's narrative."""

    length: int = Field(default=1000, gt=0)
    style: Literal["formal", "humorous"] = "formal"
    audience: Literal["schoolchildren", "adults", "specialists"] = "adults"
    language: str = "en"


class ExpectedMistake(_Frozen):
    tag: str
    kind: Literal["repair", "drop"]
    expected: str = ""


class Expected(_Frozen):
    """Ground truth for a corpus scenario (test data)."""

    narrative_chars: int
    tags_total: int
    mistakes: tuple[ExpectedMistake, ...] = Field(default=(), alias="mistake")

    model_config = ConfigDict(frozen=True, extra="ignore", populate_by_name=True)


class CorpusExhibit(_Frozen):
    exhibit: Exhibit
    folder: Path
    description: str
    scenario: str | None = None
    baseline: str | None = None
    generation: GenerationParams = Field(default_factory=GenerationParams)
    expected: Expected | None = None

    @property
    def id(self) -> str:
        return self.exhibit.id


class Corpus(_Frozen):
    folder: Path
    tour: Tour
    exhibits: tuple[CorpusExhibit, ...]

    def get(self, exhibit_id: str) -> CorpusExhibit:
        for e in self.exhibits:
            if e.id == exhibit_id:
                return e
        raise KeyError(
            f"corpus {self.folder}: no exhibit '{exhibit_id}'; it has {[e.id for e in self.exhibits]}"
        )


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as exc:
        raise ProfileError(
            f"{path}: file not found; give the path of a TOML file (the bundled tour is "
            f"{bundled_corpus_path() / 'tour.toml'}, its layout is in docs/profiles.md)"
        ) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{path}: not valid TOML: {exc}") from exc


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
            guess = difflib.get_close_matches(str(first["loc"][-1]), known, n=1)
            hint = f"did you mean '{guess[0]}'?" if guess else f"known keys: {', '.join(known)}"
            raise ProfileError(f"{path}: unknown key '{key}'; {hint}") from exc
        raise ProfileError(
            f"{path}: key '{key}': {first['msg']} (got {first.get('input')!r})"
        ) from exc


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
    """Load a tour file (TOML)."""
    p = Path(path)
    tour: Tour = _validate(Tour, _read_toml(p), p)
    return tour


def load_corpus(folder: str | Path) -> Corpus:
    """Load a corpus folder: its ``tour.toml`` and one sub-folder per exhibit."""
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
            return f.read_text(encoding="utf-8") if f.is_file() else None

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
    items.sort(key=lambda e: order.get(e.id, len(order)))
    return Corpus(folder=root, tour=tour, exhibits=tuple(items))


def bundled_corpus_path() -> Path:
    """The example corpus shipped with the package (a copy of the MENTOR-1 lab tour)."""
    return Path(str(resources.files("mentorguide").joinpath("data/corpus")))
