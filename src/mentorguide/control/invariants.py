"""The SPEC's control invariants, checked on a trace alone: :func:`check_trace`.

Used by the control property tests and by the player, experiment and backend tests, so
every run of the system can be held against the same rules. It reads only the events
(plus the profile's threshold and safe poses), never the forest's internals:

- I1 no resource is held by two executing actions at once (a composite's parts may hold
  their parent's resources);
- I2 a cancel's cause has strictly higher priority, or is ``stop``/``preempt``, or is a
  scenario action pre-empting a default/background one;
- I3 every ignore names a conflicting action of priority ≥ its own that is running or
  pending then (or says ``stopped``, ``superseded`` or ``invalid: …``), conflicting on
  the resources the ignore names (an exh planned again after a delay may need another
  arm than its request named); a
  ``same_instant`` ignore names in ``by`` a conflicting winner of strictly higher
  priority requested at the same instant (SPEC §4 rule 6);
- I4 exactly one terminal event (ignore, complete, cancel, fail) per request;
- I5 no action ≥ 75 % done is cancelled by a request; such a request is delayed and
  handled again when the action it waits for ends;
- I6 at a stop or preempt, every executing action ends at once, and every agent with a
  safe state (``safe_pose`` or ``safe_state``) is sent to it;
- I7 while stopped (after a stop, until the next ``speech_start``) nothing but the stop's
  safe poses starts;
- O1 events are written in non-decreasing ``t`` (SPEC §7: a reader that sorts by time
  must see the order of writing);
- O2 causality: the ``cancel`` of an action pre-empted by X is written before X's
  ``start`` and stamped no later (otherwise a reader sees two actions on one resource).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from mentorguide.profile.model import Profile
from mentorguide.trace import HEADER, TERMINAL_EVENTS

__all__ = ["check_trace"]

_EPS = 1e-6
_PREEMPTIBLE = frozenset({"default", "background"})
_CHECKED = frozenset({"speech_start", "request", "delay", "start"}) | TERMINAL_EVENTS
"""The events whose fields the invariants read; any other only needs its request."""
_NO_FAMILY: frozenset[str] = frozenset()  # the parent chain of an action without a parent


@dataclass
class _Act:
    action_id: str
    priority: int
    source: str
    resources: frozenset[str]
    agent: str
    action: str
    parent: str | None
    requested: float
    started: float | None = None
    duration: float = 0.0
    ended: float | None = None
    terminals: list[str] = field(default_factory=list)
    cancel_by: str | None = None
    delayed_on: str | None = None
    delay_t: float | None = None
    resolved_after_delay: float | None = None


def check_trace(events: Iterable[dict[str, Any]], profile: Profile) -> list[str]:
    """Every violated invariant I1–I7 and O1–O2, in words (empty when the trace is fine)."""
    threshold = profile.control.delay_threshold
    acts: dict[str, _Act] = {}
    problems: list[str] = []
    executing: dict[str, set[str]] = {}
    stopped = False
    stop_t: float | None = None
    stop_requests: set[str] = set()
    stop_starts: list[tuple[float, set[str]]] = []
    last_t = float("-inf")
    last_line = 0
    cancels_by: dict[str, list[tuple[float, str]]] = {}  # cause → (t, cancelled id)

    def parent_chain(a: _Act) -> set[str]:
        chain: set[str] = set()
        p = a.parent
        while p is not None and p not in chain:
            chain.add(p)
            p = acts[p].parent if p in acts else None
        return chain

    def begin_stop(t: float) -> None:
        nonlocal stopped, stop_t
        if stopped:
            return
        stopped, stop_t = True, t
        running = {aid for ids in executing.values() for aid in ids}
        stop_starts.append((t, running))

    for line, ev in enumerate(events, start=1):
        kind = ev.get("event")
        if kind == HEADER:  # the header (no ``t``) is not an event to check
            continue
        t = float(ev.get("t", 0.0))
        if t < last_t:
            problems.append(
                f"O1: event {line} ({kind} {ev.get('action_id') or ''}) at t={t} is written "
                f"after event {last_line} at t={last_t}: time goes back"
            )
        else:
            last_t, last_line = t, line
        if kind not in _CHECKED:  # speech marks, progress, ...: only I4's "no request"
            aid = ev.get("action_id")
            if aid is not None and aid not in acts:
                problems.append(f"I4: {kind} for {aid} at t={t} without a request")
            continue
        if kind == "speech_start":
            _close_stop(stop_starts, acts, profile, stop_requests, problems)
            stopped, stop_t = False, None
            stop_requests = set()
            continue
        aid = ev.get("action_id")
        if aid is None:
            continue
        a = acts.get(aid)
        if kind == "request":
            if a is not None:
                problems.append(f"I4: {aid} requested twice (t={t})")
                continue
            a = _Act(
                aid,
                int(ev.get("priority", 0)),
                str(ev.get("source", "scenario")),
                frozenset(ev.get("resources", ())),
                str(ev.get("agent", "")),
                str(ev.get("action", "")),
                ev.get("parent"),
                t,
            )
            acts[aid] = a
            if a.source == "stop":
                begin_stop(t)
                stop_requests.add(a.action)
            continue
        if a is None:
            problems.append(f"I4: {kind} for {aid} at t={t} without a request")
            continue
        if kind == "delay":
            a.delayed_on, a.delay_t = ev.get("waits_for"), t
            # a delayed exh plans its arm again as it is decided (SPEC §4 rule 4): what it
            # holds from this instant is what its delay names (a same-word loser is judged
            # on it, rule 6)
            a.resources = frozenset(ev.get("resources", a.resources))
            if a.delayed_on not in acts:
                problems.append(f"I5: {aid} delayed on unknown action {a.delayed_on!r}")
            continue
        if kind == "start":
            for cancel_t, victim in cancels_by.pop(aid, ()):
                if cancel_t > t + _EPS:
                    problems.append(
                        f"O2: {victim} was cancelled by {aid} at t={cancel_t}, later than "
                        f"{aid} started (t={t}); the cancel must be stamped no later"
                    )
            if a.delayed_on is not None:
                _check_resumed(a, acts, t, problems)
            a.started = t
            a.duration = float(ev.get("duration", 0.0))
            a.resources = frozenset(ev.get("resources", a.resources))
            if stopped and a.source != "stop":
                problems.append(f"I7: {aid} ({a.action}) started at t={t} while agents are stopped")
            family = parent_chain(a) if a.parent is not None else _NO_FAMILY
            # sorted where more than one: a problem list in the same order in every
            # process (a set's order follows the per-process string hash)
            for r in sorted(a.resources) if len(a.resources) > 1 else a.resources:
                holders = executing.get(r)
                if holders is None:
                    holders = executing[r] = set()
                for other in sorted(holders) if len(holders) > 1 else holders:
                    if other in family or aid in parent_chain(acts[other]):
                        continue
                    problems.append(
                        f"I1: {aid} ({a.action}) started at t={t} on resource '{r}' "
                        f"held by {other} ({acts[other].action})"
                    )
                holders.add(aid)
            continue
        if kind not in TERMINAL_EVENTS:
            continue
        a.terminals.append(kind)
        if len(a.terminals) > 1:
            problems.append(f"I4: {aid} ({a.action}) has terminal events {a.terminals}")
            continue
        if a.delayed_on is not None and a.started is None:
            _check_resumed(a, acts, t, problems, terminal=kind)
        a.ended = t
        if a.started is not None:
            for r in a.resources:
                holders = executing.get(r)
                if holders is not None:
                    holders.discard(aid)
        if kind == "cancel":
            by = str(ev.get("by", ""))
            a.cancel_by = by
            if by in ("stop", "preempt"):
                begin_stop(t)
            else:
                cause = acts.get(by)
                if cause is not None and cause.started is not None:
                    problems.append(
                        f"O2: {aid} ({a.action}) cancelled by {by} at t={t} is written after "
                        f"{by} started (t={cause.started}); the cancel must come first"
                    )
                else:
                    cancels_by.setdefault(by, []).append((t, aid))
                _check_cancel(a, by, acts, t, threshold, problems)
        elif kind == "ignore":
            reason = str(ev.get("reason", ""))
            if a.started is None:
                # judged on what it was decided on: a delayed exh plans its arm again
                # when handled again (SPEC §4 rule 4), so it may need other resources
                a.resources = frozenset(ev.get("resources", a.resources))
            if (
                stopped
                and a.source != "stop"
                and a.parent is None
                and reason != "stopped"
                and not reason.startswith("invalid")
            ):
                problems.append(
                    f"I7: {aid} requested while stopped was ignored for {reason!r}, not 'stopped'"
                )
            if reason == "same_instant":
                _check_same_instant(a, str(ev.get("by", "")), acts, t, problems)
            else:
                _check_ignore(a, reason, acts, t, problems)
    _close_stop(stop_starts, acts, profile, stop_requests, problems)
    for a in acts.values():
        if not a.terminals and a.source != "stop" and stop_t is None:
            continue  # still running at the end of the trace: fine before a stop
        if not a.terminals and stop_t is not None:
            problems.append(
                f"I4/I6: {a.action_id} ({a.action}) has no terminal event after the stop"
            )
    return problems


def _check_resumed(
    a: _Act, acts: dict[str, _Act], t: float, problems: list[str], terminal: str | None = None
) -> None:
    """I5: a delayed request is handled again when what it waits for ends, not before."""
    blocker = acts.get(a.delayed_on or "")
    if blocker is None:
        return
    if terminal in ("cancel", "ignore"):
        return  # pre-empted or superseded while waiting: allowed at any time
    if blocker.ended is None or t + _EPS < blocker.ended:
        problems.append(
            f"I5: {a.action_id} ({a.action}) delayed on {blocker.action_id} went on at t={t} "
            f"before it ended"
        )


def _check_cancel(
    a: _Act, by: str, acts: dict[str, _Act], t: float, threshold: float, problems: list[str]
) -> None:
    cause = acts.get(by)
    if cause is None:
        problems.append(f"I2: {a.action_id} cancelled at t={t} by unknown {by!r}")
        return
    preempting = a.source in _PREEMPTIBLE and cause.source not in _PREEMPTIBLE
    if not (cause.priority > a.priority or preempting):
        problems.append(
            f"I2: {a.action_id} ({a.action}, priority {a.priority}) cancelled at t={t} by "
            f"{by} ({cause.action}, priority {cause.priority})"
        )
    if a.started is None or a.duration <= 0.0 or a.source in _PREEMPTIBLE:
        return
    parent = acts.get(a.parent) if a.parent is not None else None
    if parent is not None and parent.cancel_by == by:
        return  # a part ends with its composite
    done = (t - a.started) / a.duration
    if done >= threshold + _EPS:
        problems.append(
            f"I5: {a.action_id} ({a.action}) cancelled at {done:.0%} done at t={t} by {by}; "
            f"it should have been delayed"
        )


def _check_ignore(
    a: _Act, reason: str, acts: dict[str, _Act], t: float, problems: list[str]
) -> None:
    if reason in ("stopped", "superseded") or reason.startswith("invalid"):
        return
    other = acts.get(reason)
    if other is None:
        problems.append(f"I3: {a.action_id} ({a.action}) ignored at t={t} for {reason!r}")
        return
    alive = other.requested <= t + _EPS and (other.ended is None or other.ended + _EPS >= t)
    if not alive or other.priority < a.priority or not (other.resources & a.resources):
        problems.append(
            f"I3: {a.action_id} ({a.action}, priority {a.priority}) ignored at t={t} for "
            f"{other.action_id} ({other.action}, priority {other.priority}), which does not "
            "conflict with it then"
        )


def _check_same_instant(
    a: _Act, by: str, acts: dict[str, _Act], t: float, problems: list[str]
) -> None:
    winner = acts.get(by)
    if (
        winner is None
        or abs(winner.requested - a.requested) > _EPS
        or abs(a.requested - t) > _EPS
        or winner.priority <= a.priority
        or not (winner.resources & a.resources)
    ):
        problems.append(
            f"I3: {a.action_id} ({a.action}) ignored at t={t} as same_instant by {by!r}, "
            "which is no higher-priority conflicting request of that instant"
        )


def _close_stop(
    stop_starts: list[tuple[float, set[str]]],
    acts: dict[str, _Act],
    profile: Profile,
    stop_requests: set[str],
    problems: list[str],
) -> None:
    """I6 for the stop period that just ended (at a speech_start or the end of the trace)."""
    if not stop_starts:
        return
    t, running = stop_starts.pop()
    stop_starts.clear()
    for aid in sorted(running):  # the same order in every process (a set's is not)
        a = acts[aid]
        if a.ended is None or a.ended > t + _EPS:
            problems.append(f"I6: {aid} ({a.action}) still executing after the stop at t={t}")
    for spec in profile.agents:
        wanted = spec.safe_action
        if wanted is not None and wanted not in stop_requests:
            problems.append(f"I6: the stop at t={t} did not send {spec.name} to {wanted}")
