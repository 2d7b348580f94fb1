"""mentorguide: a social robot tells long stories well.

An exhibit description becomes a tour guide's narrative with nonverbal action tags
(LLM or offline), and a forest of agents plays it on the robot in sync with speech,
resolving conflicts over body parts and falling back to natural default behaviour.
"""

from __future__ import annotations

from mentorguide.clock import LoopClock, RealClock, VirtualClock, VirtualEventLoop
from mentorguide.errors import (
    ActuatorFailed,
    ActuatorTimeout,
    BackendError,
    BackendUnavailable,
    GenerationError,
    LLMResponseError,
    LLMUnavailable,
    MentorguideError,
    ProfileError,
    ScenarioError,
    SpeechError,
    SpeechUnavailable,
)
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Corpus, Tour, load_corpus, load_tour
from mentorguide.trace import Trace, read_trace

__version__ = "0.1.0"

__all__ = [
    "ActuatorFailed",
    "ActuatorTimeout",
    "BackendError",
    "BackendUnavailable",
    "Corpus",
    "GenerationError",
    "LLMResponseError",
    "LLMUnavailable",
    "LoopClock",
    "MentorguideError",
    "Profile",
    "ProfileError",
    "RealClock",
    "ScenarioError",
    "SpeechError",
    "SpeechUnavailable",
    "Tour",
    "Trace",
    "VirtualClock",
    "VirtualEventLoop",
    "load_corpus",
    "load_profile",
    "load_tour",
    "read_trace",
]
