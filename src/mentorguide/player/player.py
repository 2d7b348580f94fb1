"""The scenario player: speaks a scenario and sends each tag to the controller on its word.

One :meth:`Player.play` is one scenario run, owned by one ``asyncio.TaskGroup`` (speech
plus any early cues). In order: the engine prepares the speech (the plan gives every
mark's time), speech starts and the controller's agents are activated, each mark sends
its tag's action (``controller.request(action, source="scenario", offset=…,
planned_t=…)``), and after speech ends the player waits for the controller to settle
(every agent idle, in default or in background), stops it (limbs to the safe pose) and
records ``done``. Besides each tag's ``speech_mark``, the player records the speech itself
so that metrics from the trace alone are complete (SPEC §7): every pause as a
``speech_mark`` with ``mark: "pause"`` and ``pause`` (seconds of silence from ``t``, or
from ``since`` when it was only known afterwards) and,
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
import functools
import re
from bisect import bisect_left, bisect_right
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from operator import itemgetter
from typing import Any, Protocol, TypeGuard, cast, runtime_checkable

from mentorguide.backends import conforms
from mentorguide.clock import LoopClock, VirtualEventLoop
from mentorguide.errors import RobotLost
from mentorguide.language import Action, Scenario
from mentorguide.operator import CommandResult
from mentorguide.player.speech.pauses import PAUSE_THRESHOLD, expected_end, pauses_from_onsets
from mentorguide.player.speech.plan import Pause, SpeechPlan, Word, split_words
from mentorguide.player.summary import PlaySummary, summarize
from mentorguide.player.timeline import Cue, Timeline, is_long_action
from mentorguide.protocols import (
    Ask,
    BatchController,
    Clock,
    Controller,
    RobotLiveness,
    SpeechEngine,
    SpeechEvent,
    SpeechListener,
    SpeechMark,
    Utterance,
)
from mentorguide.trace import Trace, round6

__all__ = ["PlayResult", "Player", "PreparingSpeechEngine"]


@runtime_checkable
class PreparingSpeechEngine(SpeechEngine, Protocol):
    """A speech engine that can say in advance when each mark will fire."""

    async def prepare(self, utterance: Utterance) -> SpeechPlan: ...


@dataclass(frozen=True, slots=True)
class PlayResult:
    """The outcome of one scenario run: its trace and what happened in it.

    ``duration`` is speech start → ``done`` (SPEC §7), ``speech_duration`` speech start →
    speech end, ``cues`` the tags sent, ``preempted`` whether the run was cut short,
    ``summary`` the counts of the trace's events as the run ended.
    """

    trace: Trace
    duration: float
    speech_duration: float
    cues: int
    preempted: bool
    _counted: list[dict[str, Any]] = field(repr=False, compare=False)
    """The trace's events as the run ended (a copy of the list): what ``summary`` counts."""
    _summary: PlaySummary | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def events(self) -> list[dict[str, Any]]:
        return self.trace.events

    @property
    def summary(self) -> PlaySummary:
        """:func:`~mentorguide.player.summary.summarize` of the trace's events as the run
        ended, counted when first read (a play's ~500 events: most callers never look)."""
        summary = self._summary
        if summary is None:
            summary = summarize(self._counted)
            object.__setattr__(self, "_summary", summary)  # (frozen: set once, here)
        return summary


class Player:
    """Plays scenarios on a controller in sync with a speech engine.

    ``lead`` (seconds) sends long actions (``is_long``: animations and exhibit
    interactions by default) that much before their word, when the engine plans ahead.
    ``on_speech`` sees every speech event (the live view uses the words).
    ``settle_timeout`` bounds the wait for the agents to calm down after speech,
    ``safe_timeout`` the safe-pose move after a preemption. ``words`` records every
    spoken word in the trace (pauses are always recorded); without it a virtual-time
    run is a little cheaper. ``robot`` (a :class:`~mentorguide.protocols.RobotLiveness`,
    usually the backend) is watched during the run: if it is lost, speech stops, the
    run is preempted, ``done`` gets reason ``robot_lost`` and :meth:`play` raises
    :class:`~mentorguide.errors.RobotLost` (SPEC §12).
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
        robot: RobotLiveness | None = None,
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
        self.robot = robot
        self._task: asyncio.Task[Any] | None = None
        self._run: _Run | None = None
        self._preempt_requested = False
        self._cancels = 0
        self._finished = asyncio.Event()

    @property
    def playing(self) -> bool:
        return self._task is not None

    async def play(self, scenario: Scenario, *, language: str = "en") -> PlayResult:
        """Play one scenario to ``done`` (or until preempted) and return its result."""
        if self._task is not None:
            raise RuntimeError("Player.play: a scenario is already playing; preempt it first")
        task = asyncio.current_task()
        assert task is not None, "Player.play runs in a task"
        self._task = task
        self._preempt_requested = False
        self._cancels = 0  # cancels of this task by preempt() and the robot watcher
        self._finished = asyncio.Event()
        run = _Run(self, scenario, scenario.utterance(language))
        self._run = run
        watcher = (
            asyncio.ensure_future(self._watch_robot(self.robot, run, task))
            if self.robot is not None
            else None
        )
        try:
            result = await run.execute()
        except asyncio.CancelledError:
            if run.lost is None and not self._preempt_requested:
                raise
            self._take_back_cancels(task)
            if run.lost is not None:
                raise run.lost from None
            return run.result(preempted=True)
        finally:
            self._task = None
            self._run = None
            if watcher is not None:
                watcher.cancel()
            self._finished.set()
        if run.lost is not None:  # lost while the run was already ending (safe-pose move)
            self._take_back_cancels(task)  # the watcher's cancel was absorbed there
            raise run.lost
        return result

    def _take_back_cancels(self, task: asyncio.Task[Any]) -> None:
        """Undo our own cancels of ``task`` (it goes on: the caller's awaits must work)."""
        for _ in range(self._cancels):
            if task.cancelling():
                task.uncancel()
        self._cancels = 0

    async def _watch_robot(self, robot: RobotLiveness, run: _Run, task: asyncio.Task[Any]) -> None:
        """Preempt ``run`` when the robot is lost (the error is raised by :meth:`play`)."""
        lost = await robot.wait_lost()
        if self._run is run and run.lost is None:
            run.lost = lost
            self._cancels += 1
            task.cancel()

    @property
    def paused(self) -> bool:
        """Speech is paused (or about to pause at the end of the current sentence)."""
        run = self._run
        return run is not None and run.pausing

    def pause(self) -> CommandResult:
        """Stop speech at the end of the current sentence (SPEC §11); later tags wait.

        Running actions finish and the agents stay active (defaults go on). Refused
        with ``already_paused`` or ``not_applicable`` (nothing is being spoken).
        """
        run = self._run
        if run is None:
            return CommandResult("not_applicable", "nothing is playing")
        return run.request_pause()

    def resume(self) -> CommandResult:
        """Speak on from the start of the next sentence, re-planned from that offset.

        A pause that has not reached its sentence end yet is withdrawn. Refused with
        ``not_paused`` when speech is not paused.
        """
        run = self._run
        if run is None:
            return CommandResult("not_applicable", "nothing is playing")
        return run.request_resume()

    @property
    def can_pause(self) -> bool:
        """Speech is still going on (a pause, or a question, can still take effect)."""
        run = self._run
        return run is not None and not run.speech_over

    async def until_paused(self) -> bool:
        """Wait until speech has stopped for a pause; ``False`` if the run ended first
        (or nothing is playing, or no pause was asked for)."""
        run = self._run
        if run is None or not run.pausing:
            return False
        if run.paused:
            return True
        waiter = asyncio.ensure_future(run.paused_event.wait())
        finished = asyncio.ensure_future(self._finished.wait())
        try:
            await asyncio.wait({waiter, finished}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            waiter.cancel()
            finished.cancel()
        return self._run is run and run.paused

    def spoken_text(self) -> str:
        """What the current scenario has said so far: up to the pause point when paused,
        else up to the end of the sentence being spoken (where a pause would come)."""
        run = self._run
        if run is None:
            return ""
        text, words = run.utterance.text, run.words
        if run.paused or run.pausing:
            k = run.resume_word
            end = words[k].start if k is not None and k < len(words) else len(text)
        elif run.speech_over:
            end = len(text)
        else:
            last = run._sentence_end(run._current_word(self.clock.now()))
            if last is None:
                end = run.base
            else:  # through the sentence's closing punctuation
                end = words[last + 1].start if last + 1 < len(words) else len(text)
        return text[:end].strip()

    async def interject(
        self,
        scenario: Scenario,
        *,
        language: str = "en",
        on_first_word: Callable[[float], None] | None = None,
    ) -> float:
        """Speak ``scenario`` while the run is paused (an answer to a question); its tags
        go to the same controller on their words (source ``scenario``). Returns the
        clock time of its first word. A preemption of the run stops it too.

        Refused (``RuntimeError``) when no run is paused: pause first (:meth:`pause`,
        :meth:`until_paused`).
        """
        run = self._run
        if run is None or not run.paused:
            raise RuntimeError("Player.interject: speech is not paused; pause it first")
        task = asyncio.ensure_future(run.interject(scenario, language, on_first_word))
        run.interjections.add(task)
        try:
            return await task
        finally:
            run.interjections.discard(task)

    async def preempt(self) -> None:
        """Stop the scenario now: speech, every cue and every action; limbs go safe.

        Returns when the run has finished its safe-pose move. A no-op when idle.
        """
        task = self._task
        if task is None or task is asyncio.current_task():
            return
        self._preempt_requested = True
        self._cancels += 1
        task.cancel()
        await self._finished.wait()


_SENTENCE_END = re.compile(r"[.!?…]|\n")
"""What ends a sentence in the gap between two words (SPEC §11: ``. ! ? …`` or a line end)."""


class _Run:
    """The state of one scenario run (kept off the Player so runs never share it).

    Speech is spoken in *segments*: the whole utterance, unless a pause cuts it at a
    sentence end; the resumed rest is a new utterance from the next sentence's first
    word (offsets shifted by ``base``), planned again by the engine. Offsets in events
    and in the trace are always those of the whole utterance.
    """

    def __init__(self, player: Player, scenario: Scenario, utterance: Utterance) -> None:
        self.p = player
        self.scenario = scenario
        self.utterance = utterance
        self.timeline = Timeline(())
        self.cues: dict[str, Cue] = {}
        self.instants: dict[str, tuple[Cue, ...]] = {}
        self.sent: set[str] = set()
        self.t0: float | None = None
        self.t_end: float | None = None
        self.t_done: float | None = None
        self.group: asyncio.TaskGroup | None = None
        self.plan: SpeechPlan | None = None
        self.recorder: _Recorder | None = None
        self.last_word: tuple[float, str] | None = None  # live words (no plan)
        # segments and pause state
        self.base = 0  # offset of the current segment in the whole text
        self.segment = utterance
        self.seg_t0: float | None = None
        self.speaking = False
        self.speech_over = False  # the last segment ended (settle phase)
        self.speak_task: asyncio.Task[None] | None = None
        self.early_tasks: list[asyncio.Task[None]] = []
        self.pausing = False  # a pause was accepted (stop pending or stopped)
        self.paused = False  # speech has stopped for the pause
        self.stop_at: float | None = None
        self.mark_cut: int | None = None  # marks at or after this offset wait for resume
        self.resume_word: int | None = None  # index in self.words of the next sentence
        self.stopper: asyncio.Task[None] | None = None
        self.resumed = asyncio.Event()
        self.live_offset: int | None = None  # last live word offset (engines without a plan)
        self.paused_event = asyncio.Event()  # set while speech is stopped for a pause
        self.interjections: set[asyncio.Future[float]] = set()  # answers spoken while paused
        self.silent_since: float | None = None  # speech stopped for a pause (not recorded yet)
        self.lost: RobotLost | None = None  # the robot went away during the run
        self._batch: bool | None = None  # the controller is a BatchController (asked once)

    @functools.cached_property
    def words(self) -> tuple[Word, ...]:
        """The whole utterance's words: only pausing needs them, split when first asked."""
        return split_words(self.utterance.text)

    # ------------------------------------------------------------------ the run

    async def execute(self) -> PlayResult:
        p = self.p
        finished = False
        reason: str | None = "preempt"
        try:
            await self._prepare_segment()
            start = getattr(p.clock, "start", None)
            if p.restart_clock and callable(start):
                start()
            while True:
                if not self.paused:  # (paused before its first word: nothing to say yet)
                    try:
                        async with asyncio.TaskGroup() as group:
                            self.group = group
                            self.speak_task = group.create_task(
                                p.speech.speak(self.segment, self._on_speech)
                            )
                    except BaseExceptionGroup as group_error:
                        reason = "error"
                        if len(group_error.exceptions) == 1:  # surface the one real error
                            raise group_error.exceptions[0] from None
                        raise
                    finally:
                        self.group = None
                        self.speak_task = None
                        if self.recorder is not None:  # the speech task failed or was cut
                            self.recorder.cancel()
                            self.recorder = None
                if not self.pausing:
                    break
                if not self.paused:  # speech ended before the sentence end it waited for
                    self._mark_paused(p.clock.now(), nothing_left=True)
                await self.resumed.wait()
                if not await self._next_segment():
                    # nothing left to say: the run goes on (settle) from the resume
                    p.trace.emit("resume", offset=len(self.utterance.text))
                    break
            self.speech_over = True
            self._send_unsent()  # marks an engine failed to report still get their tags
            reason = None
            try:
                async with asyncio.timeout(p.settle_timeout):
                    await p.controller.settle()
            except TimeoutError:
                reason = "settle_timeout"  # stop anyway: the safe pose still matters
            await p.controller.stop()
            finished = True
        except Exception as exc:
            reason = "error"
            if isinstance(exc, RobotLost):  # e.g. the robot's own speech service went away
                self.lost = self.lost or exc
            raise
        finally:
            self.group = None
            for interjection in list(self.interjections):
                interjection.cancel()  # an answer being spoken stops with the run
            if not finished:
                await self._abort()
                reason = reason or "preempt"
            if self.lost is not None:
                reason = "robot_lost"
            self.t_done = p.clock.now()
            p.trace.emit("done", t=self.t_done, reason=reason)
        return self.result(preempted=False)

    async def _prepare_segment(self) -> None:
        """Plan the current segment (the engine resynthesises it) and its cue times."""
        p = self.p
        plan: SpeechPlan | None = None
        if conforms(p.speech, PreparingSpeechEngine):  # (isinstance, once per class)
            plan = await cast(PreparingSpeechEngine, p.speech).prepare(self.segment)
        self.plan = plan
        self.timeline = Timeline.build(self.scenario, plan, lead=p.lead, is_long=p.is_long)
        self.cues = self.timeline.by_mark()
        self.instants = self.timeline.instants(self.utterance.text)

    async def _next_segment(self) -> bool:
        """After a resume: the rest of the text from the next sentence, planned again.
        ``False`` when nothing is left to say."""
        k = self.resume_word
        self.pausing = self.paused = False
        self.paused_event.clear()
        self.stop_at = self.mark_cut = self.resume_word = None
        self.stopper = None
        self.resumed = asyncio.Event()
        if k is None or k >= len(self.words):
            return False
        cut = self.words[k].start
        first = self.words[k - 1].end if k > 0 else 0  # marks between the sentences
        u = self.utterance
        marks = tuple(
            SpeechMark(m.name, max(0, m.offset - cut)) for m in u.marks if m.offset >= first
        )
        pauses = tuple((max(0, o - cut), sec) for o, sec in u.pauses if o >= first)
        self.base = cut
        self.segment = Utterance(u.text[cut:], u.language, marks, pauses)
        self.last_word = None
        await self._prepare_segment()
        return True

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
            _counted=list(events),
        )

    # ------------------------------------------------------------------ pause / resume

    def request_pause(self) -> CommandResult:
        if self.pausing:
            return CommandResult("already_paused", "speech is already paused")
        if self.speech_over:
            return CommandResult("not_applicable", "speech has ended; the exhibit is finishing")
        now = self.p.clock.now()
        self.pausing = True
        if not self.speaking:  # not started yet: pause before the first word
            self.resume_word = self._word_index_at_or_after(self.base)
            self.mark_cut = self.base
            self._mark_paused(now)
            return CommandResult.accepted("paused before speech")
        k = self._sentence_end(self._current_word(now))
        self.resume_word = k + 1 if k is not None else self._word_index_at_or_after(self.base)
        self.mark_cut = self.words[k].end if k is not None else self.base
        if self.resume_word >= len(self.words):  # the last sentence: it ends by itself
            return CommandResult.accepted("speech pauses at its end")
        stop_at = self._stop_time(k, now)
        self.stop_at = stop_at
        if stop_at is not None and self.group is not None:
            self.stopper = self.group.create_task(self._stop_later(stop_at))
        return CommandResult.accepted("speech pauses at the end of the sentence")

    def request_resume(self) -> CommandResult:
        if not self.pausing:
            return CommandResult("not_paused", "speech is not paused")
        if not self.paused:  # the sentence end is not reached yet: withdraw the pause
            if self.stopper is not None:
                self.stopper.cancel()
            self.pausing = False
            self.stop_at = self.mark_cut = self.resume_word = None
            self.stopper = None
            return CommandResult.accepted("pause withdrawn before the sentence ended")
        self.resumed.set()
        return CommandResult.accepted("speech resumes at the next sentence")

    async def interject(
        self,
        scenario: Scenario,
        language: str,
        on_first_word: Callable[[float], None] | None,
    ) -> float:
        """Speak an extra scenario while paused (see :meth:`Player.interject`)."""
        p = self.p
        utterance = scenario.utterance(language)
        plan: SpeechPlan | None = None
        if isinstance(p.speech, PreparingSpeechEngine):
            plan = await p.speech.prepare(utterance)
        timeline = Timeline.build(scenario, plan, lead=0.0, is_long=p.is_long)
        cues = timeline.by_mark()
        instants = timeline.instants(utterance.text)
        sent: set[str] = set()
        first_word = plan.words[0].t if plan is not None and plan.words else 0.0
        started: list[float] = []
        recorder: list[asyncio.Task[None]] = []
        # recorded as narration is (its pauses and words), marked ``interjection`` (its
        # offsets are in its own text), after the silence since speech stopped
        items = speech_items(plan, utterance.text, utterance.language) if plan else []

        async def record(t0: float) -> None:
            for record in items:
                at = record["t"]
                await p.clock.sleep_until(t0 + at)
                record["t"] = t0 + at
                record["interjection"] = True
                p.trace.append(record)

        def word_mark(t: float, w: SpeechEvent) -> None:
            p.trace.emit(
                "speech_mark",
                t=t,
                mark="word",
                offset=w.offset or 0,
                length=w.length,
                text=_word_text(utterance.text, w),
                interjection=True,
            )

        def send(names: list[str], t: float) -> None:
            group = [cues[n] for n in names if n in cues and n not in sent]
            for cue in group:
                sent.add(cue.mark)
            controller = p.controller
            if len(group) > 1 and isinstance(controller, BatchController):
                controller.request_many(
                    [Ask(c.tag.action, offset=c.tag.offset, planned_t=round6(t)) for c in group]
                )
                return
            for c in group:
                controller.request(
                    c.tag.action, source="scenario", offset=c.tag.offset, planned_t=round6(t)
                )

        def on_event(event: SpeechEvent) -> None:
            if event.kind == "start":
                started.append(event.t + first_word)
                self._silence_until(event.t + first_word)
                if on_first_word is not None:
                    on_first_word(event.t + first_word)
                if items:
                    recorder.append(asyncio.ensure_future(record(event.t)))
            elif event.kind == "word" and p.words and plan is None:
                word_mark(event.t, event)  # a live engine's word
            elif event.kind == "mark":
                name = event.name or ""
                cue = cues.get(name)
                if cue is not None and name not in sent:
                    send([c.mark for c in instants.get(name, (cue,))], event.t)
            if p.on_speech is not None and event.kind in ("mark", "word"):
                p.on_speech(event)

        try:
            await p.speech.speak(utterance, on_event)
            for task in recorder:
                await task  # (its last words are due by the speech's end)
        finally:
            for task in recorder:
                task.cancel()
        now = p.clock.now()
        self.silent_since = now  # silent again until resume or the next interjection
        send([c.mark for c in timeline if c.mark not in sent], now)
        return started[0] if started else now

    def _silence_until(self, t: float) -> None:
        """Record the silence since speech stopped for a pause (or since the last
        interjection ended), now that it ends at ``t``: written at ``t``, begun at
        ``since`` (the trace never goes back, SPEC §7)."""
        since, self.silent_since = self.silent_since, None
        if since is not None and t - since > PAUSE_THRESHOLD:
            self.p.trace.emit(
                "speech_mark", t=t, mark="pause", pause=round(t - since, 6), since=round(since, 6)
            )

    def _word_index_at_or_after(self, offset: int) -> int:
        return bisect_left([w.start for w in self.words], offset)

    def _current_word(self, now: float) -> int | None:
        """Index (in the whole text) of the word being spoken at ``now``, if any."""
        if self.plan is not None and self.seg_t0 is not None:
            at = now - self.seg_t0
            onset_offsets = [w.offset for w in self.plan.words if w.t <= at + 1e-9]
            if not onset_offsets:
                return None
            offset = self.base + (onset_offsets[-1] or 0)
        elif self.live_offset is not None:
            offset = self.live_offset
        else:
            return None
        starts = [w.start for w in self.words]
        k = bisect_right(starts, offset) - 1
        return k if k >= 0 else None

    def _sentence_end(self, k: int | None) -> int | None:
        """The last word of the sentence holding word ``k`` (None: before any word)."""
        if k is None:
            return None
        text, words = self.utterance.text, self.words
        while k + 1 < len(words) and not _SENTENCE_END.search(
            text[words[k].end : words[k + 1].start]
        ):
            k += 1
        return k

    def _stop_time(self, k: int | None, now: float) -> float | None:
        """Clock time at which word ``k`` has been spoken (``now`` at the latest
        possible: never in the past); ``None`` when the engine gives no plan."""
        if k is None:
            return now
        plan, t0 = self.plan, self.seg_t0
        if plan is None or t0 is None:
            return None  # live engine: stopped when the next sentence's first word shows
        rel_end = self.words[k].end - self.base
        rel_start = self.words[k].start - self.base
        onsets = {w.offset: w.t for w in plan.words}
        onset = onsets.get(rel_start)
        later = [w.t for w in plan.words if (w.offset or 0) >= rel_end]
        nxt = later[0] if later else plan.duration
        if onset is None:
            return max(now, t0 + nxt)
        silences = plan.pauses
        if silences is None:
            text = self.segment.text
            silences = pauses_from_onsets(
                [(w.t, _word_text(text, w)) for w in plan.words],
                plan.duration,
                self.segment.language,
            )
        ends = [start for start, _ in silences if start >= onset - 1e-9]
        end = min(ends[0], nxt) if ends else nxt
        return max(now, t0 + end)

    async def _stop_later(self, at: float) -> None:
        await self.p.clock.sleep_until(at)
        self._stop_speech(at)

    def _stop_speech(self, at: float) -> None:
        """The sentence end is reached: speech stops here, the run waits for resume."""
        if self.speak_task is not None and not self.speak_task.done():
            self.speak_task.cancel()
        for task in self.early_tasks:
            task.cancel()
        self.early_tasks = []
        if self.recorder is not None:
            self.recorder.cancel()
            self.recorder = None
        self.speaking = False
        self._mark_paused(at)
        if self.p.on_speech is not None:
            self.p.on_speech(SpeechEvent("end", at))

    def _mark_paused(self, at: float, *, nothing_left: bool = False) -> None:
        if self.paused:
            return
        self.paused = True
        self.paused_event.set()
        self.silent_since = at
        if nothing_left:
            self.resume_word = len(self.words)
        k = self.resume_word
        offset = (
            self.words[k].start
            if k is not None and k < len(self.words)
            else len(self.utterance.text)
        )
        self.p.trace.emit("pause", t=at, offset=offset)

    # ------------------------------------------------------------------ speech events

    def _on_speech(self, raw: SpeechEvent) -> None:
        p = self.p
        event = raw
        if raw.offset is not None and self.base:
            event = replace(raw, offset=raw.offset + self.base)
        if (
            self.pausing
            and self.mark_cut is not None
            and event.kind in ("mark", "word")
            and event.offset is not None
            and event.offset >= self.mark_cut
        ):
            if self.stop_at is None and not self.paused:  # live engine: stop here
                self._stop_speech(event.t)
            return  # after the pause point: waits for resume
        if event.kind == "start":
            self.seg_t0 = event.t
            self.speaking = True
            first = self.t0 is None
            if first:
                self.t0 = event.t
                p.trace.emit(
                    "speech_start", text=self.utterance.text, language=self.utterance.language
                )
                p.controller.activate()
            else:
                p.trace.emit("resume", t=event.t, offset=self.base)
                self._silence_until(event.t)  # the pause's silence, now that it is over
            if self.group is not None:
                for early in self.timeline.early_cues:
                    if early.mark not in self.sent:
                        self.early_tasks.append(
                            self.group.create_task(self._send_early(early, event.t))
                        )
                if self.plan is not None:
                    items = self._speech_items(self.plan)
                    if items:
                        self.recorder = _Recorder(self, items, event.t)
        elif event.kind == "mark":
            name = event.name or ""
            p.trace.emit("speech_mark", mark=name, offset=event.offset, planned_t=round6(event.t))
            cue = self.cues.get(name)
            if cue is not None and name not in self.sent:
                self._send(cue, event.t)
        elif event.kind == "word":
            if event.offset is not None:
                self.live_offset = event.offset
            if self.plan is None and event.offset is not None:
                self._live_word(event)
        elif event.kind == "end":
            self.speaking = False
            if self.recorder is not None:
                self.recorder.cancel()  # speech ended before its plan did
                self.recorder = None
            elif self.plan is None and self.t0 is not None:
                self._live_gap(event.t)
            if not self.pausing or self.resume_word is None or self.resume_word >= len(self.words):
                self.t_end = event.t
                p.trace.emit("speech_end")
        if p.on_speech is not None:
            p.on_speech(event)

    # ------------------------------------------------------------------ speech record

    def _speech_items(self, plan: SpeechPlan) -> list[dict[str, Any]]:
        """The plan's pauses (and words) as records, ``t`` in seconds from speech start."""
        return speech_items(
            plan, self.segment.text, self.segment.language, base=self.base, words=self.p.words
        )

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
        """Record the silence between the last live word's expected end and ``now``.

        It is known only now, and the trace never goes back (SPEC §7): the pause is
        written at ``now`` and says when it began in ``since`` (``pause`` seconds from
        ``since``).
        """
        if self.last_word is None:
            return
        end = expected_end(self.last_word[0], self.last_word[1], self.utterance.language)
        if now - end > PAUSE_THRESHOLD:
            self.p.trace.emit(
                "speech_mark", mark="pause", pause=round(now - end, 6), since=round(end, 6)
            )

    async def _send_early(self, cue: Cue, t0: float) -> None:
        assert cue.send_at is not None and cue.planned is not None
        await self.p.clock.sleep_until(t0 + cue.send_at)
        if self.pausing and self.mark_cut is not None and cue.tag.offset >= self.mark_cut:
            return  # after the pause point: sent again, re-planned, after resume
        if cue.mark not in self.sent:
            self._send(cue, t0 + cue.planned)

    def _send(self, cue: Cue, planned_t: float) -> None:
        """Send ``cue`` with every unsent cue of its instant, in one decision (rule 6)."""
        group = [c for c in self.instants.get(cue.mark, (cue,)) if c.mark not in self.sent]
        if cue not in group:
            group = [cue]
        t0 = self.seg_t0 if self.seg_t0 is not None else planned_t
        self._request(
            [(c, planned_t if c is cue or c.planned is None else t0 + c.planned) for c in group]
        )

    def _request(self, cues: list[tuple[Cue, float]]) -> None:
        for cue, _ in cues:
            self.sent.add(cue.mark)
        controller = self.p.controller
        if len(cues) > 1 and self._batches(controller):
            controller.request_many(
                [
                    Ask(c.tag.action, offset=c.tag.offset, planned_t=round6(planned))
                    for c, planned in cues
                ]
            )
            return
        for c, planned in cues:
            controller.request(
                c.tag.action, source="scenario", offset=c.tag.offset, planned_t=round6(planned)
            )

    def _batches(self, controller: Controller) -> TypeGuard[BatchController]:
        """``isinstance(controller, BatchController)``, asked once a run (a protocol's
        isinstance looks up each of its members; worked out once per class)."""
        if self._batch is None:
            self._batch = conforms(controller, BatchController)
        return self._batch

    def _send_unsent(self) -> None:
        """Tags whose marks an engine failed to report, sent now: one instant."""
        now = self.p.clock.now()
        t0 = self.seg_t0 if self.seg_t0 is not None else now
        unsent = [c for c in self.timeline if c.mark not in self.sent]
        self._request([(c, t0 + c.planned if c.planned is not None else now) for c in unsent])


class _Recorder:
    """Emits each speech item (pause, word) at its speech time, one timer per item.

    Callbacks on the loop rather than a task: what a task sleeping from item to item
    did (a step queued at start, a timer to each item's time, a step queued when it
    fires), in the same order, without a future and a coroutine resumption per word.
    On a virtual loop each timer is a lazy step, the one handle scheduled again from
    item to item; an item whose step would run alone next (nothing else due before
    it) is recorded at once, with the clock read as it would be then (a trace sink
    then sees it before the loop's time has moved: the library's sinks never read it).
    """

    __slots__ = (
        "_ahead",
        "_clock",
        "_handle",
        "_i",
        "_items",
        "_loop",
        "_run",
        "_t0",
        "_trace",
        "_virtual",
        "_woken",
    )

    def __init__(self, run: _Run, items: list[dict[str, Any]], t0: float) -> None:
        self._run = run
        self._items = items
        self._t0 = t0
        self._i = 0
        self._woken = False
        self._clock = run.p.clock
        self._trace = run.p.trace
        loop = asyncio.get_running_loop()
        self._loop = loop
        self._virtual = loop if type(loop) is VirtualEventLoop else None
        # a LoopClock moves with the virtual loop's time: read ahead by adding to it
        self._ahead = self._virtual is not None and type(self._clock) is LoopClock
        self._handle: asyncio.Handle | None = loop.call_soon(self._step)

    def cancel(self) -> None:
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None

    def _wake(self) -> None:
        self._handle = self._loop.call_soon(self._step)

    def _step(self) -> None:
        running = self._handle  # the handle this step runs from
        self._handle = None
        run, items, trace = self._run, self._items, self._trace
        i, t0, woken = self._i, self._t0, self._woken
        n = len(items)
        virtual = self._virtual
        now: float | None = None  # the clock's time, read when first needed
        vnow = 0.0  # the virtual loop's time then
        while i < n:
            record = items[i]
            t = t0 + record["t"]  # its time from speech start, until it is written
            if not woken:
                if now is None:
                    now = self._clock.now()
                    if virtual is not None:
                        vnow = virtual._virtual_now
                delay = t - now
                if delay > 0.0:  # (a float against an int compares generically)
                    if virtual is None:
                        self._i = i
                        self._woken = True  # (when the step runs, the timer has fired)
                        self._handle = self._loop.call_later(delay, self._wake)
                        return
                    due = virtual.lone_step_due(vnow + delay) if self._ahead else None
                    if due is None:
                        self._i = i
                        self._woken = True
                        self._handle = virtual.call_lazy_step_at(vnow + delay, self._step, running)
                        return
                    # its step would run alone at ``due``, next: recorded now, the clock
                    # as it would read then (grid times: the sums are exact)
                    now += due - vnow
                    vnow = due
            woken = False
            if run.stop_at is not None and t >= run.stop_at - 1e-9:
                self._i = i
                self._woken = False
                return  # the pause point: the rest is recorded after resume
            record["t"] = t  # built whole by speech_items (no None values in it)
            trace.append(record)
            i += 1
        self._i = i
        self._woken = woken


def speech_items(
    plan: SpeechPlan, text: str, language: str, *, base: int = 0, words: bool = True
) -> list[dict[str, Any]]:
    """A plan's pauses (estimated from word onsets if it has none) and, with ``words``,
    its words, as their ``speech_mark`` records in time order, none of the values
    ``None``, ``t`` the seconds from speech start (set to the time when it is written;
    no (time, record) tuples: one object fewer per word); offsets + ``base``."""
    pauses: tuple[Pause, ...] | None = plan.pauses
    if pauses is None:
        onsets = [(w.t, _word_text(text, w)) for w in plan.words]
        pauses = pauses_from_onsets(onsets, plan.duration, language)
    items: list[dict[str, Any]] = [
        {"t": at, "event": "speech_mark", "mark": "pause", "pause": seconds}
        for at, seconds in pauses
    ]
    if words:
        append = items.append
        for w in plan.events:  # (plan.words, without its tuple)
            if w.kind != "word":
                continue
            at, offset, length = w.t, w.offset or 0, w.length
            if length is not None:
                record = {
                    "t": at,
                    "event": "speech_mark",
                    "mark": "word",
                    "offset": offset + base,
                    "length": length,
                    "text": text[offset : offset + length],  # _word_text's
                }
            else:
                record = {
                    "t": at,
                    "event": "speech_mark",
                    "mark": "word",
                    "offset": offset + base,
                    "text": "",
                }
            append(record)
        items.sort(key=_at)  # stable: a pause before a word at one time
    return items


_at = itemgetter("t")


def _word_text(text: str, event: SpeechEvent) -> str:
    start = event.offset or 0
    length = event.length if event.length is not None else 0
    return text[start : start + length]
