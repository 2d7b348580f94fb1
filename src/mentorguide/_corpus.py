"""The corpus models of :mod:`mentorguide.tour`, built on first use (``tour.__getattr__``).

They read as ``mentorguide.tour`` names (``__module__`` says so) and are documented there.
No ``from __future__ import annotations`` here: the annotations are objects when the
class is made, so pydantic need not look names up in ``mentorguide.tour``, which
holds these classes only once asked for them.
"""

from pathlib import Path
from typing import Literal

from pydantic import ConfigDict, Field

from mentorguide.tour import Exhibit, Tour, _Frozen

__all__ = ["Corpus", "CorpusExhibit", "Expected", "ExpectedMistake", "GenerationParams"]


class GenerationParams(_Frozen):
    """The paper's generation parameters for one exhibit's narrative."""

    __module__ = "mentorguide.tour"

    length: int = Field(default=1000, gt=0)
    style: Literal["formal", "humorous"] = "formal"
    audience: Literal["schoolchildren", "adults", "specialists"] = "adults"
    language: str = "en"


class ExpectedMistake(_Frozen):
    __module__ = "mentorguide.tour"

    tag: str
    kind: Literal["repair", "drop"]
    expected: str = ""


class Expected(_Frozen):
    """Ground truth for a corpus scenario (test data)."""

    __module__ = "mentorguide.tour"
    narrative_chars: int
    tags_total: int
    mistakes: tuple[ExpectedMistake, ...] = Field(default=(), alias="mistake")

    model_config = ConfigDict(frozen=True, extra="ignore", populate_by_name=True)


class CorpusExhibit(_Frozen):
    __module__ = "mentorguide.tour"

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
    __module__ = "mentorguide.tour"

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
