"""Shared fixtures: the MENTOR-1 profile, the corpus (shared/ when present, else bundled)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus

REPO = Path(__file__).resolve().parent.parent
SHARED_CORPUS = REPO.parent / "shared" / "corpus"


def corpus_path() -> Path:
    """The shared corpus beside the repository, or the bundled copy of it."""
    return SHARED_CORPUS if (SHARED_CORPUS / "tour.toml").is_file() else bundled_corpus_path()


@pytest.fixture(scope="session")
def profile() -> Profile:
    return load_profile("mentor1")


@pytest.fixture(scope="session")
def corpus() -> Corpus:
    return load_corpus(corpus_path())
