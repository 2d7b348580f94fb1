"""Simulate before playing: which tags a run would lose, and why (SPEC §8).

:func:`simulate` plays a scenario in virtual time on the simulated robot with the very
code ``mentorguide play --fast`` runs (:func:`mentorguide.player.session.play_on`, the
timing-model speech, the chosen system, seed, tour and lead), and
:func:`predictions_from_trace` reads from the trace every tag that was

- **ignored** (by what, which rule: ``higher_priority_holds``, ``equal_priority_holds``,
  ``same_instant``, ``superseded``, ``stopped``),
- **delayed** (for what, how long), or
- **interrupted** (by what, at what progress, at which word).

Because the prediction *is* a run, it is exact: the same function applied to the trace
``play --fast`` writes with the same inputs gives the same predictions (tested over the
corpus and hypothesis scenarios). A 2 KB scenario simulates in a few milliseconds, so
lint (``lint --simulate``), generation (the repair loop) and the console can ask it.
"""

from __future__ import annotations

import asyncio
import bisect
import concurrent.futures
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any, Literal

from mentorguide.language import Diagnostic, Scenario, Tag, parse
from mentorguide.player.speech.plan import split_words
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Tour

__all__ = [
    "Outcome",
    "Prediction",
    "Simulation",
    "predictions_from_trace",
    "simulate",
]

Outcome = Literal["ignored", "delayed", "interrupted"]
"""What a run does to a tag that does not simply play."""


@dataclass(frozen=True, slots=True)
class Prediction:
    """One tag a run would lose or hold back, located at the tag in the source.

    ``offset`` indexes the spoken text (as :attr:`Tag.offset`); ``line``/``col`` are the
    tag in the source; ``word`` is the word it fires on. ``by`` is the cause's tag text
    (``anim:right_arm;show_space;1``), ``by_id`` its action id in the trace and
    ``by_source`` its source (``scenario``, ``default``, ``background``; ``stop``);
    ``busy_agent`` the agent the cause runs on and ``until`` when it ends (s). ``t`` is
    when it happened (s from speech start); ``delay_s`` how long a delayed tag waited;
    ``progress`` how far an interrupted action had come (0..1) and ``at_word`` the word
    being spoken then.
    """

    offset: int
    line: int
    col: int
    canonical: str
    outcome: Outcome
    rule: str | None
    by: str | None
    t: float
    delay_s: float | None = None
    progress: float | None = None
    word: str | None = None
    at_word: str | None = None
    by_id: str | None = None
    by_source: str | None = None
    busy_agent: str | None = None
    until: float | None = None
    action_id: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def message(self) -> str:
        """One sentence an author (or an LLM) can act on, with words and times."""
        where = f"`{self.canonical}` before '{self.word}'" if self.word else f"`{self.canonical}`"
        at = f" (at {self.t:.1f} s)"
        cause = self.by or "?"
        until = f" until {self.until:.1f} s" if self.until is not None else ""
        if self.outcome == "ignored":
            if self.rule == "same_instant":
                why = f"{cause} on the same word outranks it and takes {self.busy_agent}"
            elif self.rule == "superseded":
                why = f"the newer {cause} replaced it while it waited"
            elif self.rule == "stopped":
                why = "the agents are stopped"
            else:
                why = f"{self.busy_agent} is busy with {cause}{until}"
            return f"{where}{at} would be ignored: {why} (rule {self.rule})"
        if self.outcome == "delayed":
            return (
                f"{where}{at} would wait {self.delay_s or 0.0:.1f} s: {self.busy_agent} is "
                f"busy with {cause}{until} (rule {self.rule})"
            )
        spoken = f", at '{self.at_word}'" if self.at_word else ""
        return (
            f"{where} would be interrupted at {round((self.progress or 0.0) * 100)} % "
            f"({self.t:.1f} s{spoken}) by {cause}"
        )

    def diagnostic(self) -> Diagnostic:
        """The prediction as a lint diagnostic (severity ``warning``, code = outcome)."""
        return Diagnostic("warning", self.outcome, self.message(), self.line, self.col)


@dataclass(frozen=True, slots=True)
class Simulation:
    """A simulated run: its predictions, its trace events and its duration (s)."""

    predictions: tuple[Prediction, ...]
    events: tuple[dict[str, Any], ...]
    duration: float
    tags: int

    def counts(self) -> dict[str, int]:
        out = {"ignored": 0, "delayed": 0, "interrupted": 0}
        for p in self.predictions:
            out[p.outcome] += 1
        return out

    def summary(self) -> str:
        """The one-line total: ``2 ignored, 1 delayed, 0 interrupted of 14 tags``."""
        c = self.counts()
        return (
            f"{c['ignored']} ignored, {c['delayed']} delayed, {c['interrupted']} interrupted "
            f"of {self.tags} tag{'s' * (self.tags != 1)}"
        )


def simulate(
    scenario: Scenario | str,
    *,
    profile: Profile | str = "mentor1",
    tour: Tour | None = None,
    system: str = "multiagent",
    seed: int = 0,
    lead: float = 0.0,
    language: str | None = None,
    same_instant: str | None = None,
) -> Simulation:
    """Play ``scenario`` in virtual time as ``play --fast`` would and predict its losses.

    ``same_instant`` (``together``/``sequential``) overrides the profile's setting.
    Safe to call inside a running event loop (the generator's): it then runs on a
    worker thread with its own virtual loop, and returns when done (milliseconds).
    """
    from mentorguide.clock import VirtualClock
    from mentorguide.player.session import default_tour

    prof = load_profile(profile) if isinstance(profile, str) else profile
    if same_instant is not None and same_instant != prof.control.same_instant:
        prof = prof.with_control(same_instant=same_instant)
    tour = tour if tour is not None else default_tour()
    parsed = parse(scenario, prof, tour) if isinstance(scenario, str) else scenario

    def _run() -> tuple[list[dict[str, Any]], float]:
        return VirtualClock().run(_play(parsed, prof, tour, system, seed, lead, language))

    try:
        asyncio.get_running_loop()
    except RuntimeError:
        events, duration = _run()
    else:
        with concurrent.futures.ThreadPoolExecutor(1, "mentorguide-simulate") as pool:
            events, duration = pool.submit(_run).result()
    tags = sum(1 for t in parsed.tags if t.action.type != "pause")
    return Simulation(tuple(predictions_from_trace(events, parsed)), tuple(events), duration, tags)


async def _play(
    scenario: Scenario,
    profile: Profile,
    tour: Tour,
    system: str,
    seed: int,
    lead: float,
    language: str | None,
) -> tuple[list[dict[str, Any]], float]:
    """What ``play --fast`` does for one file: the sim robot, the timing model, one run."""
    from mentorguide.backends import open_backend
    from mentorguide.clock import LoopClock
    from mentorguide.player.session import play_on
    from mentorguide.player.speech import open_speech
    from mentorguide.trace import Trace

    clock = LoopClock()
    speech = open_speech("model", clock, words=False)
    async with open_backend("sim", profile) as actuator:
        trace = Trace(clock.now)
        result = await play_on(
            actuator,
            scenario,
            profile=profile,
            tour=tour,
            speech=speech,
            system=system,
            seed=seed,
            language=language,
            lead=lead,
            trace=trace,
            clock=clock,
        )
    return list(trace.events), result.duration


def predictions_from_trace(
    events: Iterable[Mapping[str, Any]], scenario: Scenario
) -> list[Prediction]:
    """Every tag of ``scenario`` the run in ``events`` ignored, delayed or interrupted.

    Tags are matched to their requests by offset and canonical text, in order. Ordered
    by the tag's place in the source, then delayed before interrupted (a tag can be
    both). Tags that were dropped as invalid are lint errors, not predictions.
    """
    evs = [e for e in events if e.get("event") != "header"]
    text = scenario.text
    words = split_words(text)
    starts = [w.start for w in words]
    pending: dict[tuple[int, str], list[Tag]] = {}
    for tag in scenario.tags:
        if tag.action.type != "pause":
            pending.setdefault((tag.offset, tag.action.render()[1:-1]), []).append(tag)
    acts: dict[str, dict[str, Any]] = {}
    tag_of: dict[str, Tag] = {}
    spoken: list[tuple[float, str]] = []  # (t, word) from the trace's word marks
    for e in evs:
        kind = e.get("event")
        if kind == "speech_mark" and e.get("mark") == "word":
            spoken.append((float(e["t"]), str(e.get("text", ""))))
            continue
        aid = e.get("action_id")
        if aid is None:
            continue
        a = acts.setdefault(str(aid), {"tag": e.get("action"), "agent": e.get("agent")})
        if kind == "request":
            a["source"] = e.get("source")
            a["requested"] = float(e["t"])
            if e.get("offset") is not None and e.get("parent") is None:
                queue = pending.get((int(e["offset"]), str(e.get("action"))))
                if queue:
                    tag_of[str(aid)] = queue.pop(0)
        elif kind == "start":
            a["started"] = float(e["t"])
            a["duration"] = float(e.get("duration", 0.0))
        elif kind == "delay":
            a["delay"] = (float(e["t"]), e.get("waits_for"), e.get("rule"))
        elif kind in ("ignore", "complete", "cancel", "fail"):
            a["end"] = (kind, float(e["t"]), e)
    spoken_t = [t for t, _ in spoken]

    def word_at(t: float) -> str | None:
        i = bisect.bisect_right(spoken_t, t + 1e-9) - 1
        return spoken[i][1] if i >= 0 else None

    def cause(cid: str | None) -> dict[str, Any]:
        c = acts.get(cid or "")
        if c is None:
            return {"by": cid, "by_id": cid}
        end = c.get("end")
        return {
            "by": c.get("tag"),
            "by_id": cid,
            "by_source": c.get("source"),
            "busy_agent": c.get("agent"),
            "until": round(end[1], 6) if end is not None else None,
        }

    out: list[tuple[tuple[int, int, int], Prediction]] = []
    for aid, tag in tag_of.items():
        a = acts[aid]
        i = bisect.bisect_left(starts, tag.offset)
        base: dict[str, Any] = {
            "offset": tag.offset,
            "line": tag.line,
            "col": tag.col,
            "canonical": tag.canonical,
            "word": words[i].text if i < len(words) else None,
            "action_id": aid,
        }
        order = (tag.line, tag.col, tag.index)
        delay = a.get("delay")
        if delay is not None:
            t_delay, waits_for, rule = delay
            resumed = a.get("started", a["end"][1] if "end" in a else t_delay)
            out.append(
                (
                    (*order[:2], 0),
                    Prediction(
                        outcome="delayed",
                        rule=rule,
                        t=round(t_delay, 6),
                        delay_s=round(resumed - t_delay, 6),
                        **base,
                        **cause(waits_for),
                    ),
                )
            )
        end = a.get("end")
        if end is None:
            continue
        kind, t_end, ev = end
        if kind == "ignore":
            reason = str(ev.get("reason", ""))
            if reason.startswith("invalid"):
                continue
            rule = ev.get("rule") or reason
            info: dict[str, Any]
            if reason in ("same_instant", "superseded"):
                info = cause(ev.get("by"))
            elif reason == "stopped":
                info = {"by": None}
            else:
                info = cause(reason)
            out.append(
                (
                    (*order[:2], 1),
                    Prediction(outcome="ignored", rule=rule, t=round(t_end, 6), **base, **info),
                )
            )
        elif kind == "cancel" and "started" in a:
            duration = a.get("duration") or 0.0
            progress = (t_end - a["started"]) / duration if duration > 0 else 1.0
            by = ev.get("by")
            info_c: dict[str, Any] = (
                cause(by) if by not in ("stop", "preempt") else {"by": by, "by_id": by}
            )
            if by in ("stop", "preempt"):
                rule = by
            else:  # the baseline's trace has no priorities
                rule = "cancel_lower" if "priority" in ev else "interrupt_all"
            out.append(
                (
                    (*order[:2], 2),
                    Prediction(
                        outcome="interrupted",
                        rule=rule,
                        t=round(t_end, 6),
                        progress=round(min(1.0, max(0.0, progress)), 3),
                        at_word=word_at(t_end),
                        **base,
                        **info_c,
                    ),
                )
            )
    out.sort(key=lambda item: item[0])
    return [p for _, p in out]
