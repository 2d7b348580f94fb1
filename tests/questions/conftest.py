"""Fixtures for question tests: the corpus tour."""

from __future__ import annotations

import pytest

from mentorguide.tour import Corpus, Tour


@pytest.fixture
def tour(corpus: Corpus) -> Tour:
    return corpus.tour
