"""Predicted conflicts in generation: as diagnostics for the LLM, then repaired locally.

SPEC §8: a generated scenario is simulated (:func:`mentorguide.predict.simulate`, the
code ``play --fast`` runs) and every tag the run would ignore, delay or interrupt is a
problem like a lint error. :func:`conflict_problems` words them for a repair round
(the tag, its word, the cause and the times); :func:`repair_conflicts` fixes what the
rounds left, locally and deterministically: the first conflicting tag (in source order)
moves to the next word where it would run without conflict and without adding any
elsewhere (up to ``reach`` words on), else it is dropped; then the next, until at most
``limit`` conflicts are left.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from mentorguide.language import Scenario, parse
from mentorguide.player.speech.plan import split_words
from mentorguide.predict import Prediction, Simulation, simulate
from mentorguide.profile import Profile
from mentorguide.tour import Tour

__all__ = ["ConflictRepair", "conflict_problems", "predict_conflicts", "repair_conflicts"]

_HINT = {
    "ignored": "move it to a later word where that part of the body is free, or remove it",
    "delayed": "move it a little later, after that action ends, or remove it",
    "interrupted": "move it so that it ends before the action that cuts it, or remove one",
}


@dataclass(frozen=True)
class ConflictRepair:
    """The outcome of the local repair: the scenario, and what moved or was dropped."""

    scenario: Scenario
    before: int
    after: int
    moves: tuple[dict[str, Any], ...] = field(default=())
    simulation: Simulation | None = None


def predict_conflicts(
    scenario: Scenario, profile: Profile, tour: Tour, *, system: str = "multiagent", seed: int = 0
) -> Simulation:
    """Simulate ``scenario`` as ``play --fast`` would (its predictions are the conflicts)."""
    return simulate(scenario, profile=profile, tour=tour, system=system, seed=seed)


def conflict_problems(predictions: Sequence[Prediction]) -> list[str]:
    """One problem line per predicted conflict, with words and times the LLM can act on."""
    return [f"line {p.line}, col {p.col}: {p.message()}; {_HINT[p.outcome]}" for p in predictions]


def repair_conflicts(
    scenario: Scenario,
    profile: Profile,
    tour: Tour,
    *,
    system: str = "multiagent",
    seed: int = 0,
    limit: int = 0,
    reach: int = 12,
) -> ConflictRepair:
    """Move or drop conflicting tags until at most ``limit`` conflicts are predicted."""
    sim = predict_conflicts(scenario, profile, tour, system=system, seed=seed)
    before = len(sim.predictions)
    moves: list[dict[str, Any]] = []
    current = scenario
    guard = 2 * len(scenario.tags) + 2
    while len(sim.predictions) > limit and guard > 0:
        guard -= 1
        p = sim.predictions[0]
        placements = [(t.offset, t.action.render()) for t in current.tags]
        try:
            i = placements.index((p.offset, p.canonical))
        except ValueError:  # cannot happen: predictions come from these tags
            break
        words = split_words(current.text)
        after = [w for w in words if w.start > p.offset][:reach]
        best: tuple[Scenario, Simulation, str] | None = None
        for w in after:
            moved = [*placements[:i], *placements[i + 1 :], (w.start, p.canonical)]
            candidate = _rebuild(current.text, moved, profile, tour)
            trial = predict_conflicts(candidate, profile, tour, system=system, seed=seed)
            clean = not any(
                q.offset == w.start and q.canonical == p.canonical for q in trial.predictions
            )
            if clean and len(trial.predictions) < len(sim.predictions):
                best = (candidate, trial, w.text)
                break
        if best is not None:
            current, sim, word = best
            moves.append(
                {"tag": p.canonical, "line": p.line, "col": p.col, "outcome": p.outcome,
                 "from_word": p.word, "to_word": word}
            )  # fmt: skip
            continue
        current = _rebuild(current.text, [*placements[:i], *placements[i + 1 :]], profile, tour)
        sim = predict_conflicts(current, profile, tour, system=system, seed=seed)
        moves.append(
            {"tag": p.canonical, "line": p.line, "col": p.col, "outcome": p.outcome,
             "from_word": p.word, "to_word": None}
        )  # fmt: skip
    return ConflictRepair(current, before, len(sim.predictions), tuple(moves), sim)


def _rebuild(
    text: str, placements: Sequence[tuple[int, str]], profile: Profile, tour: Tour
) -> Scenario:
    """The spoken text with canonical tags at the given offsets, parsed again."""
    out: list[str] = []
    prev = 0
    for offset, tag in sorted(placements, key=lambda item: item[0]):  # stable: order kept
        out.append(text[prev:offset])
        out.append(tag)
        prev = offset
    out.append(text[prev:])
    return parse("".join(out), profile, tour)
