"""mentorguide: a social robot tells long stories well.

An exhibit description becomes a tour guide's narrative with nonverbal action tags
(LLM or offline), and a forest of agents plays it on the robot in sync with speech,
resolving conflicts over body parts and falling back to natural default behaviour.
"""

from __future__ import annotations

from mentorguide.backends import Fault, SimRobot, open_backend
from mentorguide.clock import LoopClock, RealClock, VirtualClock, VirtualEventLoop
from mentorguide.control import AgentForest, Dispatcher, check_trace, resolve
from mentorguide.errors import (
    ActuatorFailed,
    ActuatorTimeout,
    BackendError,
    BackendUnavailable,
    ExportError,
    GenerationError,
    LLMResponseError,
    LLMUnavailable,
    MentorguideError,
    ProfileError,
    ScenarioError,
    SpeechError,
    SpeechUnavailable,
)
from mentorguide.experiment import (
    BaselineController,
    compute_metrics,
    run_experiment,
    write_timeline,
)
from mentorguide.generation import (
    OpenAIChatClient,
    ScenarioStore,
    generate_or_fallback,
    generate_scenario,
)
from mentorguide.language import (
    Anim,
    Brows,
    Diagnostic,
    Exh,
    Eyes,
    Facial,
    Look,
    Pause,
    Point,
    Pose,
    Scenario,
    Tag,
    Turn,
    parse,
    parse_action,
)
from mentorguide.player import EspeakEngine, Player, PlayResult, TimingModel, play_text
from mentorguide.predict import Prediction, simulate
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Corpus, Tour, load_corpus, load_tour
from mentorguide.trace import Trace, read_trace

__version__ = "0.1.0"

__all__ = [
    "ActuatorFailed",
    "ActuatorTimeout",
    "AgentForest",
    "Anim",
    "BackendError",
    "BackendUnavailable",
    "BaselineController",
    "Brows",
    "Corpus",
    "Diagnostic",
    "Dispatcher",
    "EspeakEngine",
    "Exh",
    "ExportError",
    "Eyes",
    "Facial",
    "Fault",
    "GenerationError",
    "LLMResponseError",
    "LLMUnavailable",
    "Look",
    "LoopClock",
    "MentorguideError",
    "OpenAIChatClient",
    "Pause",
    "PlayResult",
    "Player",
    "Point",
    "Pose",
    "Prediction",
    "Profile",
    "ProfileError",
    "RealClock",
    "Scenario",
    "ScenarioError",
    "ScenarioStore",
    "SimRobot",
    "SpeechError",
    "SpeechUnavailable",
    "Tag",
    "TimingModel",
    "Tour",
    "Trace",
    "Turn",
    "VirtualClock",
    "VirtualEventLoop",
    "check_trace",
    "compute_metrics",
    "generate_or_fallback",
    "generate_scenario",
    "load_corpus",
    "load_profile",
    "load_tour",
    "open_backend",
    "parse",
    "parse_action",
    "play_text",
    "read_trace",
    "resolve",
    "run_experiment",
    "simulate",
    "write_timeline",
]
