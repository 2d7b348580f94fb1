"""The scenario player: speaks a scenario and sends each tag to the controller on its word.

One :meth:`Player.play` is one scenario run, owned by one ``asyncio.TaskGroup`` (speech
plus any early cues). In order: the engine prepares the speech (the plan gives every
mark's time), speech starts and the controller's agents are activated, each mark sends
its tag's action (``controller.request(action, source="scenario", offset=…,
planned_t=…)``), and after speech ends the player waits for the controller to settle
(every agent idle, in default or in background), stops it (limbs to the safe pose) and
records ``done``. Besides each tag's ``speech_mark``, the player records the speech itself
so that metrics from the trace alone are complete (SPEC §7): every pause as a
``speech_mark`` with ``mark: "pause"`` and ``pause`` (seconds of silence from ``t``) and,
with ``words``, every word as a ``speech_mark`` with ``mark: "word"``, ``offset``,
``length`` and ``text``, each at its speech time. Their source is the engine's plan when
it prepares ahead (pauses estimated from word onsets if the plan has none), else the
engine's live ``word`` events (a pause is then recorded when the next word shows it). :meth:`Player.preempt` cancels that task group (speech stops at once)
and the controller's actions in the same clock tick; the safe-pose move runs in
``finally`` under its own deadline.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from mentorguide.language import Action, Scenario
from mentorguide.player.speech.pauses import PAUSE_THRESHOLD, expected_end, pauses_from_onsets
from mentorguide.player.speech.plan import Pause, SpeechPlan
from mentorguide.player.summary import PlaySummary, summarize
from mentorguide.player.timeline import Cue, Timeline, is_long_action
from mentorguide.protocols import (
    Clock,
    Controller,
    SpeechEngine,
    SpeechEvent,
    SpeechListener,
    Utterance,
)
from mentorguide.trace import Trace

__all__ = ["PlayResult", "Player", "PreparingSpeechEngine"]


@runtime_checkable
class PreparingSpeechEngine(SpeechEngine, Protocol):
    """A speech engine that can say in advance when each mark will fire."""

    async def prepare(self, utterance: Utterance) -> SpeechPlan: ...


@dataclass(frozen=True, slots=True)
class PlayResult:
    """The outcome of one scenario run: its trace and what happened in it.

    ``duration`` is speech start → ``done`` (SPEC §7), ``speech_duration`` speech start →
    speech end, ``cues`` the tags sent, ``preempted`` whether the run was cut short.
    """

    trace: Trace
    duration: float
    speech_duration: float
    cues: int
    preempted: bool
    summary: PlaySummary

    @property
    def events(self) -> list[dict[str, Any]]:
        return self.trace.events


class Player:
    """Plays scenarios on a controller in sync with a speech engine.

    ``lead`` (seconds) sends long actions (``is_long``: animations and exhibit
    interactions by default) that much before their word, when the engine plans ahead.
    ``on_speech`` sees every speech event (the live view uses the words).
    ``settle_timeout`` bounds the wait for the agents to calm down after speech,
    ``safe_timeout`` the safe-pose move after a preemption. ``words`` records every
    spoken word in the trace (pauses are always recorded); without it a virtual-time
    run is a little cheaper.
    """

    def __init__(
        self,
        controller: Controller,
        speech: SpeechEngine,
        *,
        clock: Clock,
        trace: Trace,
        lead: float = 0.0,
        is_long: Callable[[Action], bool] = is_long_action,
        on_speech: SpeechListener | None = None,
        restart_clock: bool = True,
        settle_timeout: float = 120.0,
        safe_timeout: float = 10.0,
        words: bool = True,
    ) -> None:
        if lead < 0:
            raise ValueError(f"Player: lead must be >= 0 seconds (got {lead})")
        self.controller = controller
        self.speech = speech
        self.clock = clock
        self.trace = trace
        trace.bind_clock(clock.now)
        self.lead = lead
        self.is_long = is_long
        self.on_speech = on_speech
        self.restart_clock = restart_clock
        self.settle_timeout = settle_timeout
        self.safe_timeout = safe_timeout
        self.words = words
        self._task: asyncio.Task[Any] | None = None
        self._preempt_requested = False
        self._finished = asyncio.Event()

    @property
    def playing(self) -> bool:
        return self._task is not None

    async def play(self, scenario: Scenario, *, language: str = "en") -> PlayResult:
        """Play one scenario to ``done`` (or until preempted) and return its result."""
        if self._task is not None:
            raise RuntimeError("Player.play: a scenario is already playing; preempt it first")
        self._task = asyncio.current_task()
        self._preempt_requested = False
        self._finished = asyncio.Event()
        run = _Run(self, scenario, scenario.utterance(language))
        try:
            return await run.execute()
        except asyncio.CancelledError:
            if self._preempt_requested and self._task is not None:
                self._task.uncancel()
                return run.result(preempted=True)
            raise
        finally:
            self._task = None
            self._finished.set()

    async def preempt(self) -> None:
        """Stop the scenario now: speech, every cue and every action; limbs go safe.

        Returns when the run has finished its safe-pose move. A no-op when idle.
        """
        task = self._task
        if task is None or task is asyncio.current_task():
            return
        self._preempt_requested = True
        task.cancel()
        await self._finished.wait()


class _Run:
    """The state of one scenario run (kept off the Player so runs never share it)."""

    def __init__(self, player: Player, scenario: Scenario, utterance: Utterance) -> None:
        self.p = player
        self.scenario = scenario
        self.utterance = utterance
        self.timeline = Timeline(())
        self.cues: dict[str, Cue] = {}
        self.sent: set[str] = set()
        self.t0: float | None = None
        self.t_end: float | None = None
        self.t_done: float | None = None
        self.group: asyncio.TaskGroup | None = None
        self.plan: SpeechPlan | None = None
        self.recorder: asyncio.Task[None] | None = None
        self.last_word: tuple[float, str] | None = None  # live words (no plan)

    # ------------------------------------------------------------------ the run

    async def execute(self) -> PlayResult:
        p = self.p
        finished = False
        reason: str | None = "preempt"
        try:
            plan: SpeechPlan | None = None
            if isinstance(p.speech, PreparingSpeechEngine):
                plan = await p.speech.prepare(self.utterance)
            self.plan = plan
            self.timeline = Timeline.build(self.scenario, plan, lead=p.lead, is_long=p.is_long)
            self.cues = self.timeline.by_mark()
            start = getattr(p.clock, "start", None)
            if p.restart_clock and callable(start):
                start()
            try:
                async with asyncio.TaskGroup() as group:
                    self.group = group
                    group.create_task(p.speech.speak(self.utterance, self._on_speech))
            except BaseExceptionGroup as group_error:
                reason = "error"
                if len(group_error.exceptions) == 1:  # surface the one real error
                    raise group_error.exceptions[0] from None
                raise
            self._send_unsent()  # marks an engine failed to report still get their tags
            reason = None
            try:
                async with asyncio.timeout(p.settle_timeout):
                    await p.controller.settle()
            except TimeoutError:
                reason = "settle_timeout"  # stop anyway: the safe pose still matters
            await p.controller.stop()
            finished = True
        except Exception:
            reason = "error"
            raise
        finally:
            self.group = None
            if not finished:
                await self._abort()
                reason = reason or "preempt"
            self.t_done = p.clock.now()
            p.trace.emit("done", t=self.t_done, reason=reason)
        return self.result(preempted=False)

    async def _abort(self) -> None:
        """Cancel every action and move to the safe pose, within ``safe_timeout``."""
        with contextlib.suppress(TimeoutError, asyncio.CancelledError):
            async with asyncio.timeout(self.p.safe_timeout):
                await self.p.controller.preempt()

    def result(self, *, preempted: bool) -> PlayResult:
        events = self.p.trace.events
        t0 = self.t0 if self.t0 is not None else 0.0
        done = self.t_done if self.t_done is not None else self.p.clock.now()
        end = self.t_end if self.t_end is not None else done
        return PlayResult(
            trace=self.p.trace,
            duration=max(0.0, done - t0),
            speech_duration=max(0.0, end - t0),
            cues=len(self.sent),
            preempted=preempted,
            summary=summarize(events),
        )

    # ------------------------------------------------------------------ speech events

    def _on_speech(self, event: SpeechEvent) -> None:
        p = self.p
        if event.kind == "start":
            self.t0 = event.t
            p.trace.emit("speech_start", text=self.utterance.text, language=self.utterance.language)
            p.controller.activate()
            if self.group is not None:
                for early in self.timeline.early_cues:
                    self.group.create_task(self._send_early(early, event.t))
                if self.plan is not None:
                    items = self._speech_items(self.plan)
                    if items:
                        self.recorder = self.group.create_task(self._record(items, event.t))
        elif event.kind == "mark":
            name = event.name or ""
            p.trace.emit("speech_mark", mark=name, offset=event.offset, planned_t=round(event.t, 6))
            cue = self.cues.get(name)
            if cue is not None and name not in self.sent:
                self._send(cue, event.t)
        elif event.kind == "word":
            if self.plan is None and event.offset is not None:
                self._live_word(event)
        elif event.kind == "end":
            if self.recorder is not None:
                self.recorder.cancel()  # speech ended before its plan did
                self.recorder = None
            elif self.plan is None and self.t0 is not None:
                self._live_gap(event.t)
            self.t_end = event.t
            p.trace.emit("speech_end")
        if p.on_speech is not None:
            p.on_speech(event)

    # ------------------------------------------------------------------ speech record

    def _speech_items(self, plan: SpeechPlan) -> list[tuple[float, dict[str, Any]]]:
        """The plan's pauses (and words) as (seconds from speech start, trace fields)."""
        text = self.utterance.text
        words = plan.words
        pauses: tuple[Pause, ...] | None = plan.pauses
        if pauses is None:
            onsets = [(w.t, _word_text(text, w)) for w in words]
            pauses = pauses_from_onsets(onsets, plan.duration, self.utterance.language)
        items: list[tuple[float, dict[str, Any]]] = [
            (at, {"mark": "pause", "pause": seconds}) for at, seconds in pauses
        ]
        if self.p.words:
            items += [
                (
                    w.t,
                    {
                        "mark": "word",
                        "offset": w.offset,
                        "length": w.length,
                        "text": _word_text(text, w),
                    },
                )
                for w in words
            ]
            items.sort(key=lambda item: item[0])  # stable: a pause before a word at one time
        return items

    async def _record(self, items: list[tuple[float, dict[str, Any]]], t0: float) -> None:
        """Emit each item at its speech time (one timer per item, on the clock)."""
        clock, trace = self.p.clock, self.p.trace
        for at, fields in items:
            t = t0 + at
            await clock.sleep_until(t)
            trace.emit("speech_mark", t=t, **fields)

    def _live_word(self, event: SpeechEvent) -> None:
        """A live word (engine without a plan): record it, and the pause before it."""
        self._live_gap(event.t)
        word = _word_text(self.utterance.text, event)
        self.last_word = (event.t, word)
        if self.p.words:
            self.p.trace.emit(
                "speech_mark",
                t=event.t,
                mark="word",
                offset=event.offset,
                length=event.length,
                text=word,
            )

    def _live_gap(self, now: float) -> None:
        """Record the silence between the last live word's expected end and ``now``."""
        if self.last_word is None:
            return
        end = expected_end(self.last_word[0], self.last_word[1], self.utterance.language)
        if now - end > PAUSE_THRESHOLD:
            self.p.trace.emit("speech_mark", t=end, mark="pause", pause=round(now - end, 6))

    async def _send_early(self, cue: Cue, t0: float) -> None:
        assert cue.send_at is not None and cue.planned is not None
        await self.p.clock.sleep_until(t0 + cue.send_at)
        if cue.mark not in self.sent:
            self._send(cue, t0 + cue.planned)

    def _send(self, cue: Cue, planned_t: float) -> None:
        self.sent.add(cue.mark)
        self.p.controller.request(
            cue.tag.action,
            source="scenario",
            offset=cue.tag.offset,
            planned_t=round(planned_t, 6),
        )

    def _send_unsent(self) -> None:
        t0 = self.t0 if self.t0 is not None else self.p.clock.now()
        for cue in self.timeline:
            if cue.mark not in self.sent:
                planned = t0 + cue.planned if cue.planned is not None else self.p.clock.now()
                self._send(cue, planned)


def _word_text(text: str, event: SpeechEvent) -> str:
    start = event.offset or 0
    length = event.length if event.length is not None else 0
    return text[start : start + length]
