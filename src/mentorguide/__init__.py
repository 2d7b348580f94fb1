"""mentorguide: a social robot tells long stories well.

An exhibit description becomes a tour guide's narrative with nonverbal action tags
(LLM or offline), and a forest of agents plays it on the robot in sync with speech,
resolving conflicts over body parts and falling back to natural default behaviour.

The names below are imported on first use (PEP 562), so ``import mentorguide`` and a
command such as ``mentorguide lint`` pay only for what they touch (no httpx, ssl, zenoh
or asyncio for a lint). Type checkers see ordinary imports.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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
        RobotBusy,
        RobotLost,
        ScenarioError,
        SpeechError,
        SpeechUnavailable,
        TraceError,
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

_EXPORTS: dict[str, str] = {
    "ActuatorFailed": "mentorguide.errors",
    "ActuatorTimeout": "mentorguide.errors",
    "AgentForest": "mentorguide.control",
    "Anim": "mentorguide.language",
    "BackendError": "mentorguide.errors",
    "BackendUnavailable": "mentorguide.errors",
    "BaselineController": "mentorguide.experiment",
    "Brows": "mentorguide.language",
    "Corpus": "mentorguide.tour",
    "Diagnostic": "mentorguide.language",
    "Dispatcher": "mentorguide.control",
    "EspeakEngine": "mentorguide.player",
    "Exh": "mentorguide.language",
    "ExportError": "mentorguide.errors",
    "Eyes": "mentorguide.language",
    "Facial": "mentorguide.language",
    "Fault": "mentorguide.backends",
    "GenerationError": "mentorguide.errors",
    "LLMResponseError": "mentorguide.errors",
    "LLMUnavailable": "mentorguide.errors",
    "Look": "mentorguide.language",
    "LoopClock": "mentorguide.clock",
    "MentorguideError": "mentorguide.errors",
    "OpenAIChatClient": "mentorguide.generation",
    "Pause": "mentorguide.language",
    "PlayResult": "mentorguide.player",
    "Player": "mentorguide.player",
    "Point": "mentorguide.language",
    "Pose": "mentorguide.language",
    "Prediction": "mentorguide.predict",
    "Profile": "mentorguide.profile",
    "ProfileError": "mentorguide.errors",
    "RealClock": "mentorguide.clock",
    "RobotBusy": "mentorguide.errors",
    "RobotLost": "mentorguide.errors",
    "Scenario": "mentorguide.language",
    "ScenarioError": "mentorguide.errors",
    "ScenarioStore": "mentorguide.generation",
    "SimRobot": "mentorguide.backends",
    "SpeechError": "mentorguide.errors",
    "SpeechUnavailable": "mentorguide.errors",
    "TraceError": "mentorguide.errors",
    "Tag": "mentorguide.language",
    "TimingModel": "mentorguide.player",
    "Tour": "mentorguide.tour",
    "Trace": "mentorguide.trace",
    "Turn": "mentorguide.language",
    "VirtualClock": "mentorguide.clock",
    "VirtualEventLoop": "mentorguide.clock",
    "check_trace": "mentorguide.control",
    "compute_metrics": "mentorguide.experiment",
    "generate_or_fallback": "mentorguide.generation",
    "generate_scenario": "mentorguide.generation",
    "load_corpus": "mentorguide.tour",
    "load_profile": "mentorguide.profile",
    "load_tour": "mentorguide.tour",
    "open_backend": "mentorguide.backends",
    "parse": "mentorguide.language",
    "parse_action": "mentorguide.language",
    "play_text": "mentorguide.player",
    "read_trace": "mentorguide.trace",
    "resolve": "mentorguide.control",
    "run_experiment": "mentorguide.experiment",
    "simulate": "mentorguide.predict",
    "write_timeline": "mentorguide.experiment",
}
"""Each public name and the module that defines it."""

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
    "RobotBusy",
    "RobotLost",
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
    "TraceError",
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


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mentorguide' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
