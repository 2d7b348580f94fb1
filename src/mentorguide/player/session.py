"""Playing a scenario end to end: robot backend, controller, speech, player, trace.

:func:`play_text` is the one-call entry point (``await play_text("Hello <facial:joy>
there", profile=...)``); :func:`run` does the same synchronously, in virtual time
(``fast=True``: a 70-second scenario in milliseconds) or in real time. The controlling
*system* is chosen by name: ``multiagent`` (:class:`mentorguide.control.Dispatcher`) or
``baseline`` (the paper's comparison); any ``ControllerFactory`` plugs in the same way.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any, Protocol

from mentorguide.clock import LoopClock, RealClock, VirtualClock
from mentorguide.errors import ScenarioError
from mentorguide.language import Action, Scenario, parse
from mentorguide.player.player import Player, PlayResult
from mentorguide.player.speech import open_speech
from mentorguide.player.timeline import is_long_action
from mentorguide.profile import Profile, load_profile
from mentorguide.protocols import (
    Actuator,
    Clock,
    Controller,
    PeopleSource,
    SpeechEngine,
    SpeechListener,
)
from mentorguide.tour import Tour, bundled_corpus_path, load_tour
from mentorguide.trace import Trace, TraceEvent, make_header, wall_start

__all__ = [
    "SYSTEMS",
    "ControllerFactory",
    "available_systems",
    "controller_factory",
    "default_tour",
    "detect_language",
    "play_on",
    "play_text",
    "run",
    "run_header",
]


class ControllerFactory(Protocol):
    """Builds a controller for one scenario: ``factory(profile, actuator, clock=…,
    trace=…, tour=…, seed=…)`` (the signature of the Dispatcher and the baseline)."""

    def __call__(
        self,
        profile: Profile,
        actuator: Actuator,
        *,
        clock: Clock,
        trace: Trace,
        tour: Tour | None = None,
        seed: int = 0,
    ) -> Controller: ...


SYSTEMS: Mapping[str, str] = {
    "multiagent": "mentorguide.control:Dispatcher",
    "baseline": "mentorguide.experiment.baseline:BaselineController",
}
"""Controlling systems by name → ``module:Class`` (imported when first asked for)."""


def controller_factory(system: str | ControllerFactory) -> ControllerFactory:
    """The controller factory for a system name (or the factory itself)."""
    if not isinstance(system, str):
        return system
    target = SYSTEMS.get(system)
    if target is None:
        raise ValueError(
            f"system '{system}': expected one of {', '.join(available_systems()) or 'none'}"
        )
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
        factory: ControllerFactory = getattr(module, attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(
            f"system '{system}' is not available in this build ({target}: {exc}); "
            f"available: {', '.join(available_systems()) or 'none'}"
        ) from exc
    return factory


def available_systems() -> tuple[str, ...]:
    """The system names whose controller can be imported here."""
    out = []
    for name, target in SYSTEMS.items():
        module_name, _, attr = target.partition(":")
        try:
            if hasattr(importlib.import_module(module_name), attr):
                out.append(name)
        except ImportError:
            continue
    return tuple(out)


def default_tour() -> Tour:
    """The bundled laboratory tour (``mentorguide.tour.bundled_corpus_path()``)."""
    return load_tour(bundled_corpus_path() / "tour.toml")


def detect_language(text: str) -> str:
    """``ru`` when most letters are Cyrillic, else ``en``."""
    letters = [ch for ch in text if ch.isalpha()]
    if not letters:
        return "en"
    cyrillic = sum(1 for ch in letters if "\u0400" <= ch <= "\u04ff")
    return "ru" if cyrillic * 2 > len(letters) else "en"


def run_header(
    profile: Profile,
    *,
    system: str | ControllerFactory,
    seed: int,
    tour: Tour | None,
    backend: str,
    virtual: bool,
    **extra: Any,
) -> TraceEvent:
    """The trace header of one run (:func:`mentorguide.trace.make_header` from the objects)."""
    name = system if isinstance(system, str) else getattr(system, "__name__", "custom")
    return make_header(
        profile=profile.name,
        system=name,
        seed=seed,
        clock="virtual" if virtual else "real",
        tour=tour.name if tour is not None else None,
        backend=backend,
        **extra,
    )


async def play_on(
    actuator: Actuator,
    scenario: Scenario,
    *,
    profile: Profile,
    tour: Tour | None = None,
    speech: SpeechEngine | str = "model",
    system: str | ControllerFactory = "multiagent",
    seed: int = 0,
    language: str | None = None,
    lead: float = 0.0,
    is_long: Callable[[Action], bool] = is_long_action,
    trace: Trace | None = None,
    clock: LoopClock | None = None,
    on_speech: SpeechListener | None = None,
    player_ready: Callable[[Player], None] | None = None,
    people: PeopleSource | None = None,
) -> PlayResult:
    """Play one parsed scenario on an open actuator (the robot stays open afterwards).

    ``people`` is the live audience (SPEC §11), passed to the controller factory only
    when given (a factory without the keyword still works without one). A ``trace``
    without a header gets this run's (:func:`run_header`) before anything is recorded;
    one that has a header keeps it (a tour's trace, say).
    """
    from mentorguide.backends import backend_name

    clock = clock or LoopClock()
    trace = trace if trace is not None else Trace(clock.now)
    trace.bind_clock(clock.now)
    if trace.header is None:
        trace.set_header(
            run_header(
                profile,
                system=system,
                seed=seed,
                tour=tour,
                backend=backend_name(actuator),
                virtual=clock.is_virtual,
                **wall_start(clock.wall_origin()),
            )
        )
    if isinstance(speech, str):
        engine = open_speech(speech, clock, words=on_speech is not None)
    else:
        engine = speech
    extra: dict[str, Any] = {"people": people} if people is not None else {}
    controller = controller_factory(system)(
        profile, actuator, clock=clock, trace=trace, tour=tour, seed=seed, **extra
    )
    from mentorguide.backends import robot_liveness

    player = Player(
        controller,
        engine,
        clock=clock,
        trace=trace,
        lead=lead,
        is_long=is_long,
        on_speech=on_speech,
        robot=robot_liveness(actuator),  # a lost robot ends the run 'robot_lost'
    )
    if player_ready is not None:
        player_ready(player)
    return await player.play(scenario, language=language or detect_language(scenario.text))


async def play_text(
    text_or_scenario: str | Scenario,
    *,
    profile: Profile | str = "mentor1",
    tour: Tour | None = None,
    backend: str = "sim",
    backend_options: Mapping[str, Any] | None = None,
    speech: SpeechEngine | str = "model",
    seed: int = 0,
    system: str | ControllerFactory = "multiagent",
    language: str | None = None,
    lead: float = 0.0,
    trace: Trace | None = None,
    on_speech: SpeechListener | None = None,
    strict: bool = False,
    people: PeopleSource | None = None,
) -> PlayResult:
    """Parse (if needed) and play a scenario on a backend opened for this run.

    ``tour`` defaults to the bundled laboratory tour (exhibit and audience positions).
    Tags with errors are dropped by the parser and not played; ``strict=True`` refuses
    such a scenario with :class:`~mentorguide.errors.ScenarioError` instead.
    """
    from mentorguide.backends import open_backend

    prof = load_profile(profile) if isinstance(profile, str) else profile
    tour = tour if tour is not None else default_tour()
    scenario = (
        parse(text_or_scenario, prof, tour)
        if isinstance(text_or_scenario, str)
        else text_or_scenario
    )
    if strict and scenario.has_errors:
        first = scenario.errors[0]
        raise ScenarioError(
            f"scenario line {first.line}, col {first.col}: {first.message} "
            f"({len(scenario.errors)} error(s)); run `mentorguide lint` and fix them, "
            "or play with strict=False to drop those tags"
        )
    async with open_backend(backend, prof, **dict(backend_options or {})) as actuator:
        return await play_on(
            actuator,
            scenario,
            profile=prof,
            tour=tour,
            speech=speech,
            system=system,
            seed=seed,
            language=language,
            lead=lead,
            trace=trace,
            on_speech=on_speech,
            people=people,
        )


def run(text_or_scenario: str | Scenario, *, fast: bool = True, **options: Any) -> PlayResult:
    """:func:`play_text` synchronously: virtual time when ``fast``, else real time."""
    clock = VirtualClock() if fast else RealClock()
    return clock.run(play_text(text_or_scenario, **options))
