"""Generate a scenario, or fall back to one the robot already has (the paper's promise).

:func:`generate_or_fallback` runs the pipeline and saves the result in the store. If the
LLM is unreachable or fails (any :class:`~mentorguide.errors.GenerationError`), the robot
still gets something to say, in this order:

1. ``stored``: the stored scenario of this exhibit closest in parameters
   (:func:`~mentorguide.generation.store.parameter_distance`: same language first, then
   length, style, audience);
2. ``base``: the exhibit's hand-written base scenario (the corpus's ``scenario.txt``);
3. ``offline``: with neither, the offline generator (no network, deterministic).

The :class:`GenerationOutcome` says which one was used and why, in words.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from mentorguide.errors import GenerationError
from mentorguide.generation.offline import OfflineStages
from mentorguide.generation.prompts import PromptSet
from mentorguide.generation.repair_loop import (
    Format,
    GenerationResult,
    Progress,
    generate_scenario,
)
from mentorguide.generation.stages import Stages
from mentorguide.generation.store import ScenarioStore, StoredScenario, describe_distance
from mentorguide.language import Scenario, parse
from mentorguide.profile import Profile, load_profile
from mentorguide.protocols import ChatClient
from mentorguide.tour import CorpusExhibit, GenerationParams, Tour

__all__ = ["GenerationOutcome", "OutcomeSource", "fallback_scenario", "generate_or_fallback"]

OutcomeSource = Literal["generated", "stored", "base", "offline"]


@dataclass(frozen=True)
class GenerationOutcome:
    """The scenario the robot will play, where it came from, and why."""

    source: OutcomeSource
    text: str
    scenario: Scenario
    exhibit_id: str
    params: GenerationParams
    reason: str
    result: GenerationResult | None = None
    saved: StoredScenario | None = None
    stored: StoredScenario | None = None
    error: GenerationError | None = None


def _parts(
    source: CorpusExhibit | str,
    params: GenerationParams | None,
    exhibit_id: str | None,
    tour: Tour | None,
    format: Format = "multiagent",
) -> tuple[str, GenerationParams, str | None]:
    if isinstance(source, CorpusExhibit):
        base = source.baseline if format == "baseline" else source.scenario
        return exhibit_id or source.id, params or source.generation, base
    ex_id = exhibit_id or "exhibit"
    return ex_id, params or GenerationParams(), None


async def fallback_scenario(
    source: CorpusExhibit | str,
    params: GenerationParams | None = None,
    *,
    profile: Profile | None = None,
    tour: Tour | None = None,
    store: ScenarioStore | None = None,
    exhibit_id: str | None = None,
    base_scenario: str | None = None,
    error: GenerationError | None = None,
    progress: Progress | None = None,
    format: Format = "multiagent",
) -> GenerationOutcome:
    """The best scenario available without an LLM: stored, else base, else offline.

    ``format="baseline"`` looks for baseline-format ones (the corpus's ``baseline.txt``).
    """
    say = progress if progress is not None else (lambda _line: None)
    prof = profile if profile is not None else load_profile("mentor1")
    ex_id, par, corpus_base = _parts(source, params, exhibit_id, tour, format)
    base = base_scenario if base_scenario is not None else corpus_base
    why = f"generation failed: {error}" if error is not None else "no LLM"
    if store is not None:
        stored = store.closest(ex_id, par, format)
        if stored is not None:
            try:
                text = stored.read_text()
            except OSError:
                text = ""
            if text.strip():
                scenario = parse(parse(text, prof, tour).render(), prof, tour)
                reason = (
                    f"{why}; using the stored scenario {stored.path} "
                    f"({describe_distance(par, stored.params)})"
                )
                say(f"fallback: {reason}")
                return GenerationOutcome(
                    "stored",
                    scenario.render(),
                    scenario,
                    ex_id,
                    par,
                    reason,
                    stored=stored,
                    error=error,
                )
    if base is not None and base.strip():
        scenario = parse(parse(base, prof, tour).render(), prof, tour)
        where = (
            f"{source.folder / ('baseline.txt' if format == 'baseline' else 'scenario.txt')}"
            if isinstance(source, CorpusExhibit)
            else "given"
        )
        reason = (
            f"{why}; no stored scenario for '{ex_id}', using the hand-written base scenario "
            f"({where})"
        )
        say(f"fallback: {reason}")
        return GenerationOutcome(
            "base", scenario.render(), scenario, ex_id, par, reason, error=error
        )
    result = await generate_scenario(
        source, par, stages=OfflineStages(), profile=prof, tour=tour, exhibit_id=ex_id,
        format=format,
    )  # fmt: skip
    reason = f"{why}; no stored or base scenario for '{ex_id}', generated one offline"
    say(f"fallback: {reason}")
    return GenerationOutcome(
        "offline", result.text, result.scenario, ex_id, par, reason, result=result, error=error
    )


async def generate_or_fallback(
    source: CorpusExhibit | str,
    params: GenerationParams | None = None,
    *,
    client: ChatClient | None = None,
    stages: Stages | None = None,
    profile: Profile | None = None,
    tour: Tour | None = None,
    store: ScenarioStore | None = None,
    exhibit_id: str | None = None,
    title: str | None = None,
    location: str | None = None,
    base_scenario: str | None = None,
    prompts: PromptSet | None = None,
    max_repair_rounds: int = 2,
    max_length_rounds: int = 2,
    progress: Progress | None = None,
    max_conflicts: int | None = 0,
    format: Format = "multiagent",
    narrative: str | None = None,
) -> GenerationOutcome:
    """Generate (and store) a scenario; on any generation error fall back (module docs).

    ``max_conflicts``: predicted conflicts the scenario may keep (``generate_scenario``).
    """
    prof = profile if profile is not None else load_profile("mentor1")
    ex_id, par, _ = _parts(source, params, exhibit_id, tour, format)
    try:
        result = await generate_scenario(
            source,
            par,
            client=client,
            stages=stages,
            profile=prof,
            tour=tour,
            exhibit_id=ex_id,
            title=title,
            location=location,
            prompts=prompts,
            max_repair_rounds=max_repair_rounds,
            max_length_rounds=max_length_rounds,
            progress=progress,
            max_conflicts=max_conflicts,
            format=format,
            narrative=narrative,
        )
    except GenerationError as exc:
        return await fallback_scenario(
            source,
            par,
            profile=prof,
            tour=tour,
            store=store,
            exhibit_id=ex_id,
            base_scenario=base_scenario,
            error=exc,
            progress=progress,
            format=format,
        )
    saved = store.save(ex_id, result.text, par, result.metadata()) if store is not None else None
    reason = f"generated by {result.generator}"
    return GenerationOutcome(
        "generated", result.text, result.scenario, ex_id, par, reason, result=result, saved=saved
    )
