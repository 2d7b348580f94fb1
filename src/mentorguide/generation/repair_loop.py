"""The generation pipeline: narrative → length check → tagging → lint → repair rounds.

:func:`generate_scenario` drives any :class:`~mentorguide.generation.stages.Stages` (an
LLM or the offline generator) through the paper's two stages and makes the promises
that SPEC §8 asks for:

1. The narrative is plain speech (tag-like text from the description or the model is
   removed) and within ±min(100, 15 %) of the target length; out of tolerance, the stage
   is asked again with the measured length, at most ``max_length_rounds`` times (then the
   closest answer is kept and a note says so).
2. The tagged text is linted with :func:`mentorguide.language.parse` against the profile
   and the tour. Error diagnostics, and a narrative that the tagging stage changed (tags
   stripped and white space normalised, then compared), go back to the stage for at most
   ``max_repair_rounds`` rounds.
3. The tagged text is also simulated (:mod:`mentorguide.generation.conflicts`, the code
   ``play --fast`` runs): every tag the run would ignore, delay or interrupt goes back to
   the LLM next to the lint errors, worded with the tag, its word, the cause and the
   times, in the same rounds, until at most ``max_conflicts`` are left (the offline
   stages get none: their tags are fixed by rule, so they go straight to step 4).
4. Whatever is left is repaired or dropped locally: the result is the parse's canonical
   render, so only catalog actions within bounds survive, whatever the description or
   the model said; then each remaining conflicting tag moves to the next word where it
   runs, or is dropped. If the tagging stage still rewrote the narrative, or failed, the
   narrative is tagged by the offline rules instead. The metadata records the conflicts
   predicted before and after.

Errors of the narrative stage (:class:`~mentorguide.errors.LLMUnavailable`,
:class:`~mentorguide.errors.LLMResponseError`) propagate: the caller falls back to a
stored scenario (:mod:`mentorguide.generation.fallback`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from mentorguide.errors import GenerationError
from mentorguide.generation.baseline import enforce_baseline, tag_baseline_narrative
from mentorguide.generation.conflicts import (
    conflict_problems,
    predict_conflicts,
    repair_conflicts,
)
from mentorguide.generation.offline import OfflineStages, tag_narrative
from mentorguide.generation.prompts import PromptSet
from mentorguide.generation.stages import LLMStages, StageContext, Stages
from mentorguide.generation.text import (
    length_bounds,
    measure,
    normalise,
    sanitise_narrative,
)
from mentorguide.language import Diagnostic, Scenario, parse
from mentorguide.language.baseline import check_baseline
from mentorguide.profile import Profile, load_profile
from mentorguide.protocols import ChatClient
from mentorguide.tour import CorpusExhibit, Exhibit, GenerationParams, Tour

__all__ = [
    "Format",
    "GenerationResult",
    "Progress",
    "generate_scenario",
    "narrative_difference",
]

Format = Literal["multiagent", "baseline"]
"""The annotation format: the multi-agent tags, or the paper's baseline (exactly one
emotion tag and one other action tag per sentence, SPEC §8)."""

Progress = Callable[[str], None]
"""Receives one human-readable line per stage and round."""


@dataclass(frozen=True)
class GenerationResult:
    """A generated scenario and how it came to be (all of it goes into the sidecar)."""

    text: str
    """The final scenario text, canonical (every tag valid for the profile and tour)."""
    scenario: Scenario
    narrative: str
    params: GenerationParams
    exhibit_id: str
    generator: str
    model: str
    base_url: str | None
    prompt_hashes: dict[str, str]
    length_rounds: int
    repair_rounds: int
    llm_diagnostics: tuple[Diagnostic, ...]
    """Diagnostics of the tagging stage's last answer, before the local repair."""
    notes: tuple[str, ...] = ()
    lint_rounds: tuple[tuple[Diagnostic, ...], ...] = ()
    """Diagnostics of every tagging answer, in order (the first answer, then each repair)."""
    requests: int = 0
    seconds: float = 0.0
    created: float = field(default_factory=time.time)
    conflicts: dict[str, Any] = field(default_factory=dict)
    """Predicted conflicts: per tagging answer, after the rounds, the local moves, final."""
    format: Format = "multiagent"
    narrative_given: bool = False
    """Whether the narrative was given (stage 1 skipped: e.g. the baseline made from the
    multi-agent scenario's narrative)."""

    @property
    def narrative_chars(self) -> int:
        return measure(self.narrative)

    def metadata(self) -> dict[str, Any]:
        """The metadata sidecar's content (JSON-ready; no credentials)."""
        return {
            "exhibit": self.exhibit_id,
            "params": self.params.model_dump(),
            "generator": self.generator,
            "model": self.model,
            "base_url": self.base_url,
            "prompt_hashes": self.prompt_hashes,
            "created": self.created,
            "seconds": round(self.seconds, 4),
            "requests": self.requests,
            "narrative_chars": self.narrative_chars,
            "length_rounds": self.length_rounds,
            "repair_rounds": self.repair_rounds,
            "diagnostics": [d.to_dict() for d in self.llm_diagnostics],
            "lint_rounds": [[d.to_dict() for d in r] for r in self.lint_rounds],
            "final_diagnostics": [d.to_dict() for d in self.scenario.diagnostics],
            "tags": len(self.scenario.tags),
            "notes": list(self.notes),
            "conflicts": self.conflicts,
            "format": self.format,
            "narrative": self.narrative,
            "narrative_given": self.narrative_given,
        }


def narrative_difference(expected: str, found: str) -> str | None:
    """``None`` when equal after white space normalisation, else where they first differ."""
    a, b = normalise(expected), normalise(found)
    if a == b:
        return None
    i = 0
    while i < min(len(a), len(b)) and a[i] == b[i]:
        i += 1
    start = max(0, i - 20)
    return f"at character {i + 1}: expected {a[start : i + 30]!r}, found {b[start : i + 30]!r}"


def _validation_tour(tour: Tour | None, exhibit_id: str) -> Tour:
    """The tour to lint against; without one, a stand-in that knows only this exhibit."""
    if tour is not None:
        return tour
    return Tour(
        name="(no tour given)", exhibits=(Exhibit(id=exhibit_id, position=(1.5, 0.0, 1.0)),)
    )


async def generate_scenario(
    source: CorpusExhibit | str,
    params: GenerationParams | None = None,
    *,
    client: ChatClient | None = None,
    stages: Stages | None = None,
    profile: Profile | None = None,
    tour: Tour | None = None,
    exhibit_id: str | None = None,
    title: str | None = None,
    location: str | None = None,
    prompts: PromptSet | None = None,
    max_repair_rounds: int = 2,
    max_length_rounds: int = 2,
    progress: Progress | None = None,
    max_conflicts: int | None = 0,
    system: str = "multiagent",
    seed: int = 0,
    format: Format = "multiagent",
    narrative: str | None = None,
) -> GenerationResult:
    """Generate one exhibit's scenario with an LLM (``client``) or offline (the default).

    ``source`` is a corpus exhibit (its description, id, title and ``[generation]``
    parameters) or a description text. ``stages`` overrides ``client`` with any
    :class:`~mentorguide.generation.stages.Stages`. ``max_conflicts``: how many predicted
    conflicts (tags ignored, delayed or interrupted when played on ``system`` with
    ``seed``) the scenario may keep; ``None`` does not simulate. ``format="baseline"``
    runs the baseline annotation stage instead of the tagging stage (its answers checked
    by :func:`~mentorguide.language.baseline.check_baseline`, then made to follow the
    rule locally; no conflict simulation: the baseline interrupts by design).
    ``narrative`` skips stage 1 (both scenarios of the experiment share one narrative).
    """
    started = time.perf_counter()
    say = progress if progress is not None else (lambda _line: None)
    prof = profile if profile is not None else load_profile("mentor1")
    if isinstance(source, CorpusExhibit):
        description = source.description
        ex_id = exhibit_id or source.id
        ex_title = title if title is not None else source.exhibit.title
        par = params if params is not None else source.generation
    else:
        description = source
        ex_id = exhibit_id or "exhibit"
        ex_title = title or ""
        par = params if params is not None else GenerationParams()
    if not normalise(description):
        raise GenerationError(f"exhibit '{ex_id}': the description is empty; nothing to narrate")
    if max_repair_rounds < 0 or max_length_rounds < 0:
        raise ValueError("generate_scenario: round limits must be >= 0")
    if max_conflicts is not None and max_conflicts < 0:
        raise ValueError("generate_scenario: max_conflicts must be >= 0 (or None)")
    prompt_set = prompts if prompts is not None else PromptSet.load(par.language)
    st: Stages = (
        stages
        if stages is not None
        else (LLMStages(client) if client is not None else OfflineStages())
    )
    ctx = StageContext(
        description=description,
        params=par,
        profile=prof,
        exhibit_id=ex_id,
        exhibit_title=ex_title,
        tour=tour,
        location=location,
        prompts=prompt_set,
    )
    lint_tour = _validation_tour(tour, ex_id)
    notes: list[str] = []
    low, high = length_bounds(par.length)

    baseline = format == "baseline"
    tag_stage = getattr(st, "tag_baseline", None) if baseline else st.tag
    repair_stage = getattr(st, "repair_baseline", None) if baseline else st.repair
    if tag_stage is None or repair_stage is None:
        raise GenerationError(
            f"stages {st.name!r} have no baseline annotation stage (tag_baseline, "
            "repair_baseline); use LLMStages or OfflineStages, or format='multiagent'"
        )

    # ---------------------------------------------------------------- stage 1
    given = narrative is not None
    length_rounds = 0
    if narrative is not None:
        narrative = sanitise_narrative(narrative)
        if not narrative:
            raise GenerationError(f"exhibit '{ex_id}': the given narrative has no text")
        say(f"narrative: given, {measure(narrative)} chars")
    else:
        say(
            f"narrative: {st.name}, {par.length} chars ({low}..{high}), {par.style}, "
            f"{par.audience}, {par.language}"
        )
        narrative = sanitise_narrative(await st.narrate(ctx))
        if not narrative:
            raise GenerationError(f"exhibit '{ex_id}': the narrative stage answered no text")
    best = narrative
    while not given and not low <= measure(narrative) <= high and length_rounds < max_length_rounds:
        length_rounds += 1
        say(
            f"length: {measure(narrative)} chars is outside {low}..{high}; asking again "
            f"({length_rounds}/{max_length_rounds})"
        )
        answer = sanitise_narrative(await st.fit_length(ctx, narrative, measure(narrative)))
        if answer:
            narrative = answer
            if abs(measure(narrative) - par.length) < abs(measure(best) - par.length):
                best = narrative
    if not given and not low <= measure(narrative) <= high:
        narrative = best
        notes.append(
            f"narrative length {measure(narrative)} chars stays outside {low}..{high} after "
            f"{length_rounds} length round(s); kept the closest answer"
        )
    say(f"narrative: {measure(narrative)} chars")

    # ---------------------------------------------------------------- stage 2
    say(f"{'baseline annotation' if baseline else 'tagging'}: {st.name}")
    tagged: str | None
    try:
        tagged = await tag_stage(ctx, narrative)
    except GenerationError as exc:
        notes.append(f"tagging stage failed ({exc}); tagged the narrative offline")
        say("tagging: the stage failed; tagging the narrative offline")
        tagged = None
    repair_rounds = 0
    scenario: Scenario | None = None
    changed: str | None = None
    lint_rounds: list[tuple[Diagnostic, ...]] = []
    conflict_rounds: list[int] = []
    simulate_rounds = (
        max_conflicts is not None and not baseline and not isinstance(st, OfflineStages)
    )
    while tagged is not None:
        scenario = parse(tagged, prof, lint_tour)
        lint_rounds.append(scenario.diagnostics)
        changed = narrative_difference(narrative, scenario.text)
        errors = scenario.errors
        say(
            f"lint: {len(scenario.tags)} tags, {len(errors)} error(s), "
            f"{len(scenario.warnings)} warning(s)" + (", narrative changed" if changed else "")
        )
        problems = [f"line {d.line}, col {d.col}: {d.message}" for d in errors]
        if baseline and not changed:
            problems += [
                f"line {d.line}, col {d.col}: {d.message}" for d in check_baseline(scenario, prof)
            ]
        if simulate_rounds and not changed:
            assert max_conflicts is not None
            predicted = predict_conflicts(scenario, prof, lint_tour, system=system, seed=seed)
            conflict_rounds.append(len(predicted.predictions))
            say(f"simulate: {predicted.summary()}")
            if len(predicted.predictions) > max_conflicts:
                problems += conflict_problems(predicted.predictions)
        if changed:
            problems.insert(
                0, f"the narrative text was changed ({changed}); insert tags only, change no words"
            )
        if not problems or repair_rounds >= max_repair_rounds:
            break
        repair_rounds += 1
        say(
            f"repair: round {repair_rounds}/{max_repair_rounds}, {len(problems)} problem(s) sent back"
        )
        try:
            tagged = await repair_stage(ctx, narrative, tagged, problems)
        except GenerationError as exc:
            notes.append(f"repair round {repair_rounds} failed ({exc}); repairing locally")
            say("repair: the stage failed; repairing locally")
            break
    llm_diagnostics = scenario.diagnostics if scenario is not None else ()
    if scenario is None or changed:
        if changed:
            notes.append(
                f"the tagging stage changed the narrative ({changed}) after {repair_rounds} "
                f"repair round(s); tagged the narrative offline instead"
            )
            say("tagging: narrative was rewritten; tagging it offline instead")
        offline_tag = tag_baseline_narrative if baseline else tag_narrative
        offline_text = offline_tag(
            narrative,
            profile=prof,
            exhibit_id=ex_id,
            exhibit_ids=lint_tour.exhibit_ids,
            language=par.language,
        )
        scenario = parse(offline_text, prof, lint_tour)
    elif scenario.has_errors:
        notes.append(
            f"{len(scenario.errors)} tag error(s) left after {repair_rounds} repair round(s); "
            f"dropped locally"
        )
    final_text = scenario.render()
    final = parse(final_text, prof, lint_tour)
    if baseline and check_baseline(final, prof):
        enforced = enforce_baseline(final, prof)
        notes.append(
            f"{len(check_baseline(final, prof))} sentence(s) broke the baseline format after "
            f"{repair_rounds} repair round(s); fixed locally: dropped {list(enforced.dropped)}, "
            f"added {list(enforced.added)}"
        )
        final = parse(parse(enforced.text, prof, lint_tour).render(), prof, lint_tour)
        final_text = final.render()
    conflicts: dict[str, Any] = {}
    if max_conflicts is not None and not baseline:
        fixed = repair_conflicts(
            final, prof, lint_tour, system=system, seed=seed, limit=max_conflicts
        )
        conflicts = {
            "system": system,
            "seed": seed,
            "max_conflicts": max_conflicts,
            "rounds": conflict_rounds,
            "before": conflict_rounds[0] if conflict_rounds else fixed.before,
            "before_local": fixed.before,
            "after": fixed.after,
            "local": list(fixed.moves),
        }
        if fixed.moves:
            moved = sum(1 for m in fixed.moves if m["to_word"] is not None)
            notes.append(
                f"{fixed.before} predicted conflict(s) left after {repair_rounds} repair "
                f"round(s); repaired locally: {moved} tag(s) moved to a later word, "
                f"{len(fixed.moves) - moved} dropped; {fixed.after} left"
            )
            say(f"conflicts: {fixed.before} → {fixed.after} (local repair)")
            final = fixed.scenario
            final_text = final.render()
    say(f"done: {len(final.tags)} tags, {measure(final.text)} spoken chars")
    model = getattr(st, "model", st.name)
    return GenerationResult(
        text=final_text,
        scenario=final,
        narrative=narrative,
        params=par,
        exhibit_id=ex_id,
        generator=st.name,
        model=str(model),
        base_url=getattr(st, "base_url", None),
        prompt_hashes=(
            st.prompt_hashes(ctx) if isinstance(st, OfflineStages) else prompt_set.hashes
        ),
        length_rounds=length_rounds,
        repair_rounds=repair_rounds,
        llm_diagnostics=tuple(llm_diagnostics),
        notes=tuple(notes),
        lint_rounds=tuple(lint_rounds),
        requests=int(getattr(st, "requests", 0)),
        seconds=time.perf_counter() - started,
        conflicts=conflicts,
        format=format,
        narrative_given=given,
    )
