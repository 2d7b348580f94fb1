"""The tour's behaviour tree (SPEC §10), built with py_trees.

```
[-] tour
    --> intro                          speak the tour's [intro]
    ⟳ exhibits in order                one pass of the subtree per exhibit (goto/repeat jump)
        [?] exhibit
            [-] visit
                --> safe state         every agent safe before the base moves
                ↻ reach the stand      navigation, one retry
                    --> navigate
                --> present            stored/generated/base scenario, played on the forest
            [-] recover
                --> wait for the robot up to recover_timeout when it was lost
                --> apologise          a short spoken apology, then the next exhibit
    --> outro                          speak the tour's [outro]
```

Leaves that take time are :class:`AsyncLeaf` s: ``initialise`` starts an asyncio task,
``update`` reports RUNNING until it is done, and ``terminate(INVALID)`` (py_trees' stop,
when a jump or a higher branch interrupts) cancels the task. The tree is ticked by the
:class:`~mentorguide.guide.runner.TourRunner` on the project's clock whenever a leaf
finishes or an operator command arrives (and at least every ``tick_period``), so one tree
runs in real time on a robot and in virtual time in tests.
"""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

import py_trees
from py_trees.common import Status

if TYPE_CHECKING:
    from mentorguide.guide.runner import TourRunner

__all__ = [
    "Apologise",
    "AsyncLeaf",
    "ExhibitLoop",
    "Navigate",
    "Present",
    "SafeState",
    "Speak",
    "WaitForRobot",
    "build_tree",
    "render_tree",
]


class AsyncLeaf(py_trees.behaviour.Behaviour):
    """A leaf whose work is a coroutine run as an asyncio task.

    The work returns SUCCESS or FAILURE. While the tour is paused between steps or an
    operator jump is pending, a fresh leaf does not start its work (it waits, RUNNING);
    a leaf inside the exhibit loop that was interrupted by a jump stays RUNNING until the
    loop stops it (``holds_for_jump``).
    """

    holds_for_jump = True

    def __init__(self, name: str, runner: TourRunner) -> None:
        super().__init__(name)
        self.runner = runner
        self.task: asyncio.Task[Status] | None = None

    async def work(self) -> Status:  # pragma: no cover - overridden
        raise NotImplementedError

    def initialise(self) -> None:
        """A new activity: start the work unless the tour is held."""
        self.task = None
        self._start()

    def _start(self) -> None:
        if self.task is None and not self.runner.held(self.holds_for_jump):
            self.task = self.runner.spawn(self._run())

    async def _run(self) -> Status:
        self.runner.current_leaf = self.name
        return await self.work()

    def update(self) -> Status:
        if self.task is None:
            self._start()
            return Status.RUNNING
        if not self.task.done():
            return Status.RUNNING
        if self.holds_for_jump and (self.task.cancelled() or self.runner.jump is not None):
            return Status.RUNNING  # interrupted: the exhibit loop stops this branch
        if self.task.cancelled():
            return Status.SUCCESS
        return self.task.result()

    def terminate(self, new_status: Status) -> None:
        """Cancelling a leaf cancels its task (a jump, or the tour ending)."""
        if new_status == Status.INVALID and self.task is not None and not self.task.done():
            self.task.cancel()
            self.runner.cut(self.task)  # it records its own end (a move's nav_fail) first
        if new_status == Status.INVALID:
            self.task = None


class Speak(AsyncLeaf):
    """Speak one of the tour's own scenarios: ``intro`` or ``outro``."""

    holds_for_jump = False

    def __init__(self, name: str, runner: TourRunner, part: str) -> None:
        super().__init__(name, runner)
        self.part = part

    async def work(self) -> Status:
        await self.runner.speak_part(self.part)
        return Status.SUCCESS


class SafeState(AsyncLeaf):
    """Every agent in its safe state before the base moves (SPEC §10)."""

    async def work(self) -> Status:
        await self.runner.safe_state()
        return Status.SUCCESS


class Navigate(AsyncLeaf):
    """Drive to the current exhibit's stand (SUCCESS at once when it has none)."""

    async def work(self) -> Status:
        return Status.SUCCESS if await self.runner.navigate() else Status.FAILURE


class Present(AsyncLeaf):
    """Choose the exhibit's scenario and play it on the forest."""

    async def work(self) -> Status:
        return Status.SUCCESS if await self.runner.present() else Status.FAILURE


class WaitForRobot(AsyncLeaf):
    """After a lost robot: wait up to ``recover_timeout`` for it (FAILURE: robot_lost)."""

    async def work(self) -> Status:
        return Status.SUCCESS if await self.runner.wait_for_robot() else Status.FAILURE


class Apologise(AsyncLeaf):
    """A short spoken apology for the exhibit that could not be presented."""

    async def work(self) -> Status:
        await self.runner.apologise()
        return Status.SUCCESS


class ExhibitLoop(py_trees.decorators.Decorator):
    """One pass of the exhibit subtree per exhibit, in order; operator jumps (skip,
    repeat, goto, stop) stop the running pass and move the cursor."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, runner: TourRunner):
        super().__init__(name=name, child=child)
        self.runner = runner

    def initialise(self) -> None:
        self.runner.begin_exhibits()

    def update(self) -> Status:
        runner = self.runner
        if runner.jump is not None:
            self.decorated.stop(Status.INVALID)
            if runner.unwinding():  # a cut move records its end before the visit ends
                return Status.RUNNING
            return Status.SUCCESS if runner.take_jump() else Status.RUNNING
        status = self.decorated.status
        if status == Status.RUNNING:
            runner.note_exhibit_started()
            return Status.RUNNING
        if status not in (Status.SUCCESS, Status.FAILURE):
            return Status.RUNNING
        more = runner.finish_exhibit(presented_ok=status == Status.SUCCESS)
        if runner.lost_for_good:
            return Status.FAILURE
        if not more:
            return Status.SUCCESS
        self.decorated.stop(Status.INVALID)
        return Status.RUNNING


def build_tree(runner: TourRunner) -> py_trees.behaviour.Behaviour:
    """The tour's tree for ``runner`` (intro and outro only when the tour has them)."""
    visit = py_trees.composites.Sequence(
        "visit",
        memory=True,
        children=[
            SafeState("safe state", runner),
            py_trees.decorators.Retry(
                "reach the stand (one retry)",
                Navigate("navigate", runner),
                num_failures=1 + runner.nav_retries,
            ),
            Present("present", runner),
        ],
    )
    recover = py_trees.composites.Sequence(
        "recover",
        memory=True,
        children=[WaitForRobot("wait for the robot", runner), Apologise("apologise", runner)],
    )
    exhibit = py_trees.composites.Selector("exhibit", memory=True, children=[visit, recover])
    children: list[py_trees.behaviour.Behaviour] = []
    if runner.has_part("intro"):
        children.append(Speak("intro", runner, "intro"))
    if runner.order:  # a tour with no exhibit to visit is its intro and outro
        children.append(ExhibitLoop("exhibits in order", exhibit, runner))
    if runner.has_part("outro"):
        children.append(Speak("outro", runner, "outro"))
    return py_trees.composites.Sequence("tour", memory=True, children=children)


def render_tree(root: py_trees.behaviour.Behaviour, *, status: bool = False) -> str:
    """The tree as text (``mentorguide tour --show-tree``); ``status`` marks each node."""
    return str(py_trees.display.unicode_tree(root, show_status=status))
