"""What the robot does with a question (SPEC §11): pause, look, think, answer, resume.

:class:`QuestionFlow` handles one ``question [PERSON] TEXT`` operator command on a
playing :class:`~mentorguide.player.Player`:

1. ``question`` is traced at once and the answer is started at once (offline, or the
   LLM under its timeout: :func:`~mentorguide.questions.answer.answer_question`), so it
   is made while the current sentence ends.
2. Speech pauses at the end of the current sentence (the player's own pause).
3. In the same tick the robot turns its gaze to the person (``look:listener`` resolved
   to that person: a tracked id, or the index of a tour listener; without a person,
   eye contact's usual choice; if the head is still busy with a running gesture, which
   a pause lets finish, as soon as it is free) and, unless the answer is already made
   (offline), shows it is thinking: :data:`THINKING` (a thinking pose and a questioning
   face) as a filler (source ``background``) that the answer's own tags pre-empt, shown
   at least :data:`THINKING_MIN_SECONDS`. While the question lasts, eye contact stays
   on the person.
4. When the answer is ready, the arm goes back to neutral after a thinking gesture
   (unless the answer's first tags use that arm themselves) and the answer is spoken as
   a short scenario whose tags fire on its words; ``answer`` is traced at its first word
   (text, source, latency from the question).
5. Speech resumes with the next sentence, unless the operator had paused it before.
"""

from __future__ import annotations

import asyncio
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from mentorguide.control.commands import CommandBuilder, action_agent
from mentorguide.control.forest import AgentForest
from mentorguide.errors import ScenarioError
from mentorguide.language import Exh, Look, Scenario, parse_action
from mentorguide.operator import CommandResult, OperatorCommand
from mentorguide.player.player import Player
from mentorguide.protocols import ChatClient, Clock, Source
from mentorguide.questions.answer import DEFAULT_TIMEOUT, Answer, AnswerContext, answer_question
from mentorguide.trace import Trace

__all__ = ["THINKING", "QuestionFlow", "apply_commands"]

THINKING: tuple[str, ...] = ("pose:right_arm;thinking", "facial:question")
"""The thinking gesture and expression shown while the answer is made."""

THINKING_MIN_SECONDS = 0.3
"""Once shown, the thinking gesture stays at least this long before the answer is spoken
(an answer made a moment after the pause would otherwise cut it off as a twitch); an
answer already made when speech pauses (offline) is spoken without it."""

_AFTER_THINKING = "pose:right_arm;neutral"


@dataclass
class _Pending:
    command: OperatorCommand
    t: float
    answer: asyncio.Task[Answer]


class QuestionFlow:
    """Answers questions on one player. ``context`` gives what an answer is made from (it
    is called when the question comes, with what has been said so far); ``client`` and
    ``timeout`` are the LLM's (no client: offline answers)."""

    def __init__(
        self,
        player: Player,
        context: Callable[[str], AnswerContext],
        *,
        clock: Clock,
        trace: Trace,
        client: ChatClient | None = None,
        timeout: float = DEFAULT_TIMEOUT,
    ) -> None:
        self.player = player
        self.context = context
        self.clock = clock
        self.trace = trace
        self.client = client
        self.timeout = timeout
        self._lock = asyncio.Lock()
        self.answers: list[Answer] = []

    def can_answer(self) -> CommandResult:
        """Whether a question can be answered now: while the scenario still speaks."""
        if not self.player.can_pause:
            return CommandResult(
                "not_applicable",
                "questions are answered while the robot speaks; this speech has ended",
            )
        return CommandResult.accepted("answering at the end of the sentence")

    async def ask(self, command: OperatorCommand) -> CommandResult:
        """Handle one question command to its end (answer spoken, speech resumed)."""
        if command.verb != "question" or not command.text:
            return CommandResult("not_applicable", "not a question")
        t = self.clock.now()
        self.trace.emit(
            "question",
            t=t,
            text=command.text,
            person=_person_value(command.person),
            source=command.source,
        )
        ctx = self.context(self.player.spoken_text())
        answer = asyncio.ensure_future(
            answer_question(command.text, ctx, client=self.client, timeout=self.timeout)
        )
        try:
            async with self._lock:  # one question at a time, in arrival order
                return await self._answer(_Pending(command, t, answer), ctx.language)
        finally:
            if not answer.done():
                answer.cancel()

    async def _answer(self, q: _Pending, language: str) -> CommandResult:
        player = self.player
        pause = player.pause()
        operator_paused = pause.code == "already_paused"  # (questions come one at a time)
        if not pause.ok and pause.code != "already_paused":
            return pause  # (the speech ended meanwhile: no answer, the question stays traced)
        if not await player.until_paused():
            return CommandResult("not_applicable", "the scenario ended before the pause")
        builder = _builder(player)
        if builder is not None:
            builder.attend(_person_value(q.command.person))
        gaze: asyncio.Future[None] | None = None
        try:
            gaze = asyncio.ensure_future(self._look_at_asker())
            if not q.answer.done():
                await asyncio.sleep(0)  # an answer made at once (offline) is ready now
            thinking = not q.answer.done()
            if thinking:  # shown only while there is an answer to wait for
                shown = self.clock.now()
                self._request(THINKING, source="background")
            answer = await q.answer
            self.answers.append(answer)
            scenario: Scenario = answer.scenario
            if thinking:
                await self.clock.sleep_until(shown + THINKING_MIN_SECONDS)
                if not self._first_instant_moves_the_arm(scenario):
                    self._request((_AFTER_THINKING,))

            def first_word(at: float) -> None:
                self.trace.emit(
                    "answer",
                    t=at,
                    text=answer.spoken,
                    source=answer.source,
                    latency=round(at - q.t, 6),
                    note=answer.note or None,
                    person=_person_value(q.command.person),
                )

            await player.interject(scenario, language=language, on_first_word=first_word)
        finally:
            if gaze is not None and not gaze.done():
                gaze.cancel()
            if builder is not None:
                builder.attend(None)
        if operator_paused:
            return CommandResult.accepted("answered; speech stays paused (the operator paused it)")
        player.resume()
        return CommandResult.accepted("answered; speech resumes at the next sentence")

    async def _look_at_asker(self) -> None:
        """Look at the person now; if the head is busy (an exhibit gesture finishing),
        as soon as it is free (while the question lasts)."""
        controller = self.player.controller
        forest = getattr(controller, "forest", None)
        profile = getattr(controller, "profile", None)
        if profile is None:
            return
        look = parse_action("look:listener", profile)
        aid = controller.request(look, source="scenario")
        if not isinstance(forest, AgentForest) or aid in forest.alive:
            return
        head = profile.subtree_resources[action_agent(look, profile)]
        ceiling = profile.priorities.background
        await forest.wait_until(lambda: not forest.busy(head, above=ceiling))
        controller.request(look, source="scenario")

    def _request(self, tags: tuple[str, ...], source: Source = "scenario") -> None:
        """Request ``tags`` now through the controller. The thinking gesture is a filler
        (source ``background``): the answer's own tags pre-empt it at once (SPEC §4 rule 3)."""
        controller = self.player.controller
        profile = getattr(controller, "profile", None)
        for tag in tags:
            action = parse_action(tag, profile) if profile is not None else Look(target="listener")
            controller.request(action, source=source)

    def _first_instant_moves_the_arm(self, scenario: Scenario) -> bool:
        """Whether the answer's first tags (before its second word) use the thinking arm:
        then they, not a neutral pose, end the thinking gesture."""
        profile = getattr(self.player.controller, "profile", None)
        if profile is None or not scenario.tags:
            return False
        words = scenario.text.split()
        first_end = scenario.text.find(words[0]) + len(words[0]) if words else 0
        arm = parse_action(_AFTER_THINKING, profile)
        needed = profile.subtree_resources[action_agent(arm, profile)]
        for tag in scenario.tags:
            if tag.offset > first_end:
                break
            if isinstance(tag.action, Exh):
                return True
            try:
                agent = action_agent(tag.action, profile)
            except ScenarioError:
                continue
            if profile.subtree_resources.get(agent, frozenset()) & needed:
                return True
        return False


def _builder(player: Player) -> CommandBuilder | None:
    forest = getattr(player.controller, "forest", None)
    return forest.builder if isinstance(forest, AgentForest) else None


def _person_value(person: str | None) -> str | int | None:
    """A question's person: a tour listener's index (digits) or a tracked id."""
    if person is None:
        return None
    return int(person) if re.fullmatch(r"\d+", person) else person


async def apply_commands(
    player: Player,
    commands: Sequence[OperatorCommand],
    *,
    flow: QuestionFlow,
    clock: Clock,
    trace: Trace,
) -> None:
    """Apply scripted operator commands to one playing scenario (``play --operator``):
    each at its time ``at`` (seconds since speech started), traced as an ``operator``
    event with its ``result``. ``pause``, ``resume`` and ``question`` act on the player;
    ``stop``, ``preempt`` and ``skip`` preempt the scenario; ``repeat`` and ``goto`` need
    a tour and are refused (``no_tour``). Start it before the scenario plays: it waits
    for the scenario's ``speech_start``."""
    started = asyncio.Event()

    def sink(event: dict[str, object]) -> None:
        if event.get("event") == "speech_start":
            started.set()

    trace.add_sink(sink)
    questions: set[asyncio.Task[CommandResult]] = set()
    try:
        await started.wait()
        for command in sorted(commands, key=lambda c: c.at or 0.0):
            await clock.sleep_until(command.at or 0.0)
            if not player.playing:
                trace.emit("operator", **command.trace_fields(), result="no_tour")
                continue
            result: CommandResult
            if command.verb == "pause":
                result = player.pause()
            elif command.verb == "resume":
                result = player.resume()
            elif command.verb == "question":
                result = flow.can_answer()
                if result.ok:
                    task = asyncio.ensure_future(flow.ask(command))
                    questions.add(task)
                    task.add_done_callback(questions.discard)
            elif command.verb in ("stop", "preempt", "skip"):
                result = CommandResult.accepted("scenario preempted")
            else:
                result = CommandResult("no_tour", f"'{command.verb}' needs a tour")
            trace.emit("operator", **command.trace_fields(), result=result.code)
            if command.verb in ("stop", "preempt", "skip"):
                await player.preempt()
        if questions:
            await asyncio.gather(*questions, return_exceptions=True)
    finally:
        trace.remove_sink(sink)
        for task in questions:
            task.cancel()
