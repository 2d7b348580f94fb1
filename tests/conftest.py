"""Shared fixtures: the MENTOR-1 profile, the corpus (shared/ when present, else bundled)."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus

# Property tests check invariants, not speed: on a loaded 2-core CI machine hypothesis'
# timing checks (deadline, too_slow) fail tests whose properties hold. Tests that set
# their own settings keep these unless they override them.
settings.register_profile(
    "mentorguide", deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("mentorguide")

# A suite started in the background by a shell without job control (``cmd &`` in a
# script) inherits SIGINT ignored, and so would every process it starts: the Ctrl-C
# tests need it delivered, as a terminal delivers it.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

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
