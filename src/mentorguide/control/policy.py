"""Conflict rules as pure, synchronous functions: :func:`resolve` and :func:`interrupt`.

:func:`resolve` is Algorithm 1 (SPEC §4), the multi-agent rule; :func:`interrupt` is the
baseline's rule (SPEC §6). Both have the signature of :class:`Policy`, so the forest
takes either: it asks its policy what to do with every request and then carries the
:class:`Decision` out (cancel, start, park as delayed, or ignore). Nothing here awaits,
reads a clock or touches the trace, so the policy can be read against the SPEC rule by
rule, tested branch by branch, and called 50 000 times a second.

The conflicting set is read from an index *by resource*: for every resource the request
needs, the running or pending actions that hold it. Because only leaves own resources,
an action holding a resource the request needs is always on the request's agent, one of
its ancestors or one of its descendants; the scope check below makes that explicit and
drops ancestors for ``from_parent`` requests. The cost of a decision is therefore bounded
by the tree's depth, never by the number of agents.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

__all__ = [
    "PREEMPTIBLE_SOURCES",
    "Decision",
    "Entry",
    "Policy",
    "Request",
    "Rule",
    "conflicting",
    "interrupt",
    "resolve",
]

PREEMPTIBLE_SOURCES: frozenset[str] = frozenset({"default", "background"})
"""Sources whose actions any scenario action pre-empts at once (SPEC §4 rule 3)."""

Rule = Literal[
    "stopped",
    "no_conflict",
    "preempt_default",
    "higher_priority_holds",
    "delay_nearly_done",
    "cancel_lower",
    "equal_priority_holds",
    "interrupt_all",
    "same_instant",
]
"""The rule of SPEC §4 (or, for ``interrupt_all``, §6) a decision applied (named in
tests and docs). ``same_instant`` (rule 6) is the forest's: the policy decides one
request, the forest names a request lost to a winner of the same instant."""


@dataclass(slots=True, eq=False)
class Entry:
    """A running or pending (delayed) action as the policy sees it.

    ``started`` is the clock time it started executing, ``None`` while it is pending.
    """

    action_id: str
    agent: str
    priority: int
    resources: frozenset[str]
    source: str
    duration: float
    started: float | None = None
    parent: str | None = None

    def done(self, now: float) -> float:
        """Fraction completed at ``now`` (0 while pending, or without a duration)."""
        if self.started is None or self.duration <= 0.0:
            return 0.0
        return (now - self.started) / self.duration


@dataclass(frozen=True, slots=True)
class Request:
    """What is asked: an action on ``agent`` at ``priority`` needing ``resources``
    (in a fixed order, so that decisions do not depend on hashing).

    ``scope`` is the agent itself with its ancestors and descendants, and ``ancestors``
    its ancestors alone (both precomputed from the profile by the forest).
    """

    agent: str
    priority: int
    resources: Sequence[str]
    source: str
    scope: frozenset[str]
    ancestors: frozenset[str]
    from_parent: bool = False


@dataclass(slots=True)
class Decision:
    """The policy's answer: ``execute`` (after cancelling ``cancel``), ``ignore`` or ``delay``.

    ``reason`` names the conflicting action for an ignore (or ``stopped``); ``waits_for``
    is the action a delayed request waits for; ``supersedes`` is the agent's older
    pending action that the delayed or executed request replaces (ignored with reason
    ``superseded``).
    Treat it as read-only (it is not frozen only because frozen dataclasses are slow
    to build, and one is built per request).
    """

    kind: Literal["execute", "ignore", "delay"]
    rule: Rule
    reason: str | None = None
    cancel: tuple[Entry, ...] = field(default=())
    waits_for: Entry | None = None
    supersedes: Entry | None = None


_NO_CONFLICT = Decision("execute", "no_conflict")
_STOPPED = Decision("ignore", "stopped", reason="stopped")


_NOTHING: frozenset[str] = frozenset()


def conflicting(request: Request, holders: Mapping[str, Iterable[Entry]]) -> list[Entry]:
    """The conflicting set: running or pending actions on the request's agent, its
    ancestors (unless ``from_parent``) and its descendants that hold a resource it needs."""
    scope = request.scope
    skip = request.ancestors if request.from_parent else _NOTHING
    resources = request.resources
    if len(resources) == 1:  # the common case: a leaf's action, no duplicates possible
        held = holders.get(resources[0])
        if not held:  # nothing holds it (most starts): no comprehension to run
            return []
        return [e for e in held if e.agent in scope and e.agent not in skip]
    found: dict[int, Entry] = {}
    for resource in resources:
        for e in holders.get(resource, ()):
            if e.agent in scope and e.agent not in skip:
                found[id(e)] = e
    return list(found.values())


def resolve(
    request: Request,
    holders: Mapping[str, Iterable[Entry]],
    *,
    now: float,
    stopped: bool,
    pending: Entry | None = None,
    threshold: float = 0.75,
) -> Decision:
    """Decide one request (SPEC §4). ``holders`` maps each resource to the running or
    pending actions holding it; ``pending`` is the agent's own delayed action, if any
    (a new delay supersedes it); ``threshold`` is the profile's ``delay_threshold``.

    The rules are applied in the SPEC's order, except that rule 3 comes before C is
    chosen: default and background actions never block a scenario action, so they are
    set aside first (and cancelled if the request executes).
    """
    # 1. A stopped agent ignores everything but the safe-pose move of a stop.
    if stopped and request.source != "stop":
        return _STOPPED

    resources = request.resources
    if len(resources) == 1 and not holders.get(resources[0]):
        return _NO_CONFLICT  # nothing holds a leaf's one resource (most starts)
    found = conflicting(request, holders)
    if not found:
        return _NO_CONFLICT

    # 3. Default and background actions are pre-empted at once by any scenario action and
    #    never make it wait: they are set aside before C is chosen, and cancelled if the
    #    request executes.
    preempted: tuple[Entry, ...] = ()
    if request.source in PREEMPTIBLE_SOURCES:
        blocking = found
    else:
        blocking = []
        set_aside: list[Entry] = []
        for e in found:
            (set_aside if e.source in PREEMPTIBLE_SOURCES else blocking).append(e)
        preempted = tuple(set_aside)
        if not blocking:
            return Decision("execute", "preempt_default", cancel=preempted)

    # The agent's own delayed action is not C for a request of at least its priority:
    # the newer request supersedes it (if it is not ignored), whatever it waits behind.
    p_a = request.priority
    own_pending: tuple[Entry, ...] = ()
    if pending is not None and pending.priority <= p_a and len(blocking) > 1:
        rest = [e for e in blocking if e is not pending]
        if len(rest) < len(blocking):
            blocking, own_pending = rest, (pending,)

    # 2. The highest-priority conflicting action C; among equals the running one that is
    #    furthest along (a pending action only when nothing of its priority runs).
    c = blocking[0] if len(blocking) == 1 else max(blocking, key=lambda e: _rank(e, now))
    p_c = c.priority

    if p_c > p_a:
        return Decision("ignore", "higher_priority_holds", reason=c.action_id)

    if p_c == p_a and not _nearly_done(c, now, threshold):
        return Decision("ignore", "equal_priority_holds", reason=c.action_id)

    # P_C ≤ P_a and a long-running conflicting action is ≥ 75 % done: wait for it. C
    # itself when it is that far; otherwise a lower one that is (cancelling it would
    # break invariant I5), the one that ends last.
    nearly = c if _nearly_done(c, now, threshold) else _last_nearly_done(blocking, now, threshold)
    if nearly is not None:
        supersedes = pending if pending is not None and pending is not nearly else None
        return Decision("delay", "delay_nearly_done", waits_for=nearly, supersedes=supersedes)

    lower = tuple(e for e in blocking if e.priority < p_a)
    return Decision(
        "execute",
        "cancel_lower",
        cancel=preempted + lower,
        supersedes=own_pending[0] if own_pending else None,
    )


def interrupt(
    request: Request,
    holders: Mapping[str, Iterable[Entry]],
    *,
    now: float,
    stopped: bool,
    pending: Entry | None = None,
    threshold: float = 0.75,
) -> Decision:
    """The baseline's rule (SPEC §6): the new action interrupts every conflicting action.

    Priorities, sources and progress play no part: every running or pending action in
    the conflicting set (:func:`conflicting`, so a composite's parts still skip their
    parent) is cancelled and the request executes. It never delays, so ``pending``
    (which only a delay supersedes) and ``threshold`` are accepted for the
    :class:`Policy` signature and unused. A stopped agent ignores all but a stop's
    safe-pose move, as in :func:`resolve`.
    """
    del now, pending, threshold
    if stopped and request.source != "stop":
        return _STOPPED
    found = conflicting(request, holders)
    if not found:
        return _NO_CONFLICT
    # Composites first: cancelling one cancels its parts; a part cancelled before its
    # parent would end the parent as complete.
    found.sort(key=lambda e: e.parent is not None)
    return Decision("execute", "interrupt_all", cancel=tuple(found))


class Policy(Protocol):
    """The signature of a conflict rule the forest can run: :func:`resolve`, :func:`interrupt`."""

    def __call__(
        self,
        request: Request,
        holders: Mapping[str, Iterable[Entry]],
        /,
        *,
        now: float,
        stopped: bool,
        pending: Entry | None = ...,
        threshold: float = ...,
    ) -> Decision: ...


def _rank(e: Entry, now: float) -> tuple[int, bool, float]:
    """Order for choosing C: priority, then running before pending, then furthest along."""
    return (e.priority, e.started is not None, e.done(now))


def _nearly_done(e: Entry, now: float, threshold: float) -> bool:
    """Long-running, started, not a default/background, and at least ``threshold`` done."""
    return (
        e.started is not None
        and e.duration > 0.0
        and e.source not in PREEMPTIBLE_SOURCES
        and e.done(now) >= threshold
    )


def _last_nearly_done(entries: Iterable[Entry], now: float, threshold: float) -> Entry | None:
    best: Entry | None = None
    for e in entries:
        if _nearly_done(e, now, threshold) and (
            best is None or e.started + e.duration > best.started + best.duration  # type: ignore[operator]
        ):
            best = e
    return best
