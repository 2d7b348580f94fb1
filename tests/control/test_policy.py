"""Algorithm 1 (SPEC §4) and the baseline's rule (SPEC §6), one test per rule, on the
pure policy functions."""

from __future__ import annotations

import pytest

from mentorguide.control.policy import (
    Entry,
    Policy,
    Request,
    conflicting,
    interrupt,
    resolve,
)
from mentorguide.profile import Profile


def _request(
    profile: Profile,
    agent: str,
    priority: int,
    *,
    source: str = "scenario",
    from_parent: bool = False,
) -> Request:
    return Request(
        agent,
        priority,
        sorted(profile.subtree_resources[agent]),
        source,
        frozenset((agent, *profile.ancestors[agent], *profile.descendants[agent])),
        frozenset(profile.ancestors[agent]),
        from_parent,
    )


def _entry(
    profile: Profile,
    aid: str,
    agent: str,
    priority: int,
    *,
    started: float | None = 0.0,
    duration: float = 2.0,
    source: str = "scenario",
) -> Entry:
    return Entry(aid, agent, priority, profile.subtree_resources[agent], source, duration, started)


def _holders(*entries: Entry) -> dict[str, list[Entry]]:
    index: dict[str, list[Entry]] = {}
    for e in entries:
        for r in sorted(e.resources):
            index.setdefault(r, []).append(e)
    return index


BOTH = pytest.mark.parametrize("policy", [resolve, interrupt], ids=["resolve", "interrupt"])
"""Rules 1 and "no conflict" are the same in Algorithm 1 and in the baseline's rule."""


@BOTH
def test_stopped_agent_ignores_with_reason_stopped(profile: Profile, policy: Policy) -> None:
    d = policy(_request(profile, "right_arm", 3), {}, now=0.0, stopped=True)
    assert (d.kind, d.reason, d.rule) == ("ignore", "stopped", "stopped")


@BOTH
def test_stop_source_passes_a_stopped_agent(profile: Profile, policy: Policy) -> None:
    d = policy(_request(profile, "right_arm", 100, source="stop"), {}, now=0.0, stopped=True)
    assert d.kind == "execute"


@BOTH
def test_no_conflict_executes(profile: Profile, policy: Policy) -> None:
    left = _entry(profile, "a1", "left_arm", 3)
    d = policy(_request(profile, "right_arm", 3), _holders(left), now=0.5, stopped=False)
    assert (d.kind, d.rule, d.cancel) == ("execute", "no_conflict", ())


def test_conflicting_set_is_restricted_to_shared_resources(profile: Profile) -> None:
    brows = _entry(profile, "a1", "brows", 5)
    arm = _entry(profile, "a2", "left_arm", 5)
    found = conflicting(_request(profile, "right_arm", 3), _holders(brows, arm))
    assert found == []
    found = conflicting(_request(profile, "both_arms", 3), _holders(brows, arm))
    assert found == [arm]


def test_higher_priority_conflict_ignores_naming_it(profile: Profile) -> None:
    c = _entry(profile, "a1", "right_arm", 4)
    d = resolve(_request(profile, "right_arm", 3), _holders(c), now=1.9, stopped=False)
    assert (d.kind, d.rule, d.reason) == ("ignore", "higher_priority_holds", "a1")


def test_higher_priority_ancestor_ignores_a_child(profile: Profile) -> None:
    c = _entry(profile, "a1", "both_arms", 3)
    d = resolve(_request(profile, "right_arm", 2), _holders(c), now=0.1, stopped=False)
    assert (d.kind, d.reason) == ("ignore", "a1")


@pytest.mark.parametrize("p_a", [3, 4])
def test_nearly_done_conflict_delays(profile: Profile, p_a: int) -> None:
    c = _entry(profile, "a1", "right_arm", 3, started=0.0, duration=2.0)
    d = resolve(_request(profile, "right_arm", p_a), _holders(c), now=1.5, stopped=False)
    assert (d.kind, d.rule, d.waits_for) == ("delay", "delay_nearly_done", c)


def test_delay_threshold_is_the_profiles(profile: Profile) -> None:
    c = _entry(profile, "a1", "right_arm", 3, started=0.0, duration=2.0)
    d = resolve(
        _request(profile, "right_arm", 3), _holders(c), now=1.2, stopped=False, threshold=0.5
    )
    assert d.kind == "delay"
    d = resolve(_request(profile, "right_arm", 3), _holders(c), now=1.2, stopped=False)
    assert d.kind == "ignore"


def test_newer_delay_supersedes_older_pending(profile: Profile) -> None:
    c = _entry(profile, "a1", "right_arm", 3, started=0.0, duration=2.0)
    old = _entry(profile, "a2", "right_arm", 3, started=None)
    d = resolve(
        _request(profile, "right_arm", 3), _holders(c, old), now=1.8, stopped=False, pending=old
    )
    assert (d.kind, d.waits_for, d.supersedes) == ("delay", c, old)


def test_lower_priority_conflict_is_cancelled_with_every_other_lower(profile: Profile) -> None:
    right = _entry(profile, "a1", "right_arm", 2, duration=1.0)
    left = _entry(profile, "a2", "left_arm", 3, started=0.1)
    head = _entry(profile, "a3", "head", 2)
    d = resolve(
        _request(profile, "head_and_arms", 4), _holders(right, left, head), now=0.5, stopped=False
    )
    assert (d.kind, d.rule) == ("execute", "cancel_lower")
    assert {e.action_id for e in d.cancel} == {"a1", "a2", "a3"}


def test_lower_priority_nearly_done_delays_instead_of_being_cancelled(profile: Profile) -> None:
    right = _entry(profile, "a1", "right_arm", 2, started=0.0, duration=1.0)  # 90 % at t=0.9
    left = _entry(profile, "a2", "left_arm", 3, started=0.8, duration=2.0)  # 5 %
    d = resolve(_request(profile, "both_arms", 4), _holders(right, left), now=0.9, stopped=False)
    assert (d.kind, d.waits_for) == ("delay", right)


def test_equal_priority_under_threshold_ignores(profile: Profile) -> None:
    c = _entry(profile, "a1", "right_arm", 3)
    d = resolve(_request(profile, "right_arm", 3), _holders(c), now=1.0, stopped=False)
    assert (d.kind, d.rule, d.reason) == ("ignore", "equal_priority_holds", "a1")


@pytest.mark.parametrize("source,priority", [("default", 0), ("background", 1)])
def test_default_and_background_preempted_at_once_never_delay(
    profile: Profile, source: str, priority: int
) -> None:
    c = _entry(profile, "a1", "right_arm", priority, started=0.0, duration=1.0, source=source)
    d = resolve(_request(profile, "right_arm", 2), _holders(c), now=0.95, stopped=False)
    assert (d.kind, d.rule, d.cancel) == ("execute", "preempt_default", (c,))


def test_scenario_action_preempts_default_even_at_lower_override_priority(profile: Profile) -> None:
    c = _entry(profile, "a1", "head", 1, source="background")
    d = resolve(_request(profile, "head", 0), _holders(c), now=0.1, stopped=False)
    assert d.kind == "execute" and d.cancel == (c,)


def test_default_request_never_delays_for_a_default(profile: Profile) -> None:
    c = _entry(profile, "a1", "head", 0, started=0.0, duration=0.5, source="default")
    d = resolve(
        _request(profile, "head", 0, source="default"), _holders(c), now=0.45, stopped=False
    )
    assert (d.kind, d.rule) == ("ignore", "equal_priority_holds")


def test_background_request_replaces_default(profile: Profile) -> None:
    c = _entry(profile, "a1", "left_arm", 0, source="default")
    d = resolve(
        _request(profile, "left_arm", 1, source="background"), _holders(c), now=0.2, stopped=False
    )
    assert (d.kind, d.rule, d.cancel) == ("execute", "cancel_lower", (c,))


def test_override_priority_decides_like_the_tag_priority(profile: Profile) -> None:
    c = _entry(profile, "a1", "right_arm", 3)
    d = resolve(_request(profile, "right_arm", 5), _holders(c), now=0.1, stopped=False)
    assert (d.kind, d.cancel) == ("execute", (c,))


def test_from_parent_skips_ancestors(profile: Profile) -> None:
    composite = Entry("a1", "android", 4, frozenset({"right_arm", "head"}), "scenario", 2.5, 0.0)
    req = _request(profile, "right_arm", 4, from_parent=True)
    assert resolve(req, _holders(composite), now=0.0, stopped=False).kind == "execute"
    req = _request(profile, "right_arm", 4)
    assert resolve(req, _holders(composite), now=0.0, stopped=False).kind == "ignore"


def test_descendants_are_in_the_conflicting_set(profile: Profile) -> None:
    child = _entry(profile, "a1", "left_arm", 3)
    d = resolve(_request(profile, "both_arms", 3), _holders(child), now=0.2, stopped=False)
    assert (d.kind, d.reason) == ("ignore", "a1")


def test_pending_higher_priority_action_holds_its_slot(profile: Profile) -> None:
    pending = _entry(profile, "a2", "right_arm", 4, started=None)
    d = resolve(_request(profile, "right_arm", 3), _holders(pending), now=0.2, stopped=False)
    assert (d.kind, d.reason) == ("ignore", "a2")


# ---------------------------------------------------------------- interrupt (SPEC §6)
# (its "stopped" and "no_conflict" branches are the parametrized tests above)


def test_interrupt_cancels_every_conflicting_holder_whatever_its_priority(
    profile: Profile,
) -> None:
    higher = _entry(profile, "a1", "right_arm", 9)  # resolve: ignore
    nearly = _entry(profile, "a2", "left_arm", 3, started=0.0, duration=1.0)  # resolve: delay
    default = _entry(profile, "a3", "head", 0, source="default")
    pending = _entry(profile, "a4", "right_arm", 3, started=None)
    face = _entry(profile, "a5", "brows", 3)  # another subtree: untouched
    holders = _holders(higher, nearly, default, pending, face)
    request = _request(profile, "head_and_arms", 3)
    d = interrupt(request, holders, now=0.9, stopped=False, pending=pending, threshold=0.75)
    assert (d.kind, d.rule) == ("execute", "interrupt_all")
    assert {e.action_id for e in d.cancel} == {"a1", "a2", "a3", "a4"}
    assert (d.waits_for, d.supersedes) == (None, None)
    assert resolve(request, holders, now=0.9, stopped=False).kind == "ignore"


def test_interrupt_cancels_a_composite_before_its_parts(profile: Profile) -> None:
    composite = _entry(profile, "a1", "android", 3)
    part = Entry("a2", "right_arm", 3, frozenset({"right_arm"}), "scenario", 2.0, 0.0, "a1")
    holders = {"right_arm": [part, composite]}  # an index in the wrong order
    d = interrupt(_request(profile, "right_arm", 3), holders, now=0.5, stopped=False)
    assert [e.action_id for e in d.cancel] == ["a1", "a2"]


def test_interrupt_part_of_a_composite_skips_its_parent(profile: Profile) -> None:
    composite = _entry(profile, "a1", "android", 3)
    request = _request(profile, "right_arm", 3, from_parent=True)
    d = interrupt(request, _holders(composite), now=0.5, stopped=False)
    assert (d.kind, d.rule, d.cancel) == ("execute", "no_conflict", ())


def test_rule2_only_a_long_running_action_delays(profile: Profile) -> None:
    """ "C is long-running (has a duration)": an instant action is never waited for."""
    res = sorted(profile.subtree_resources["right_arm"])
    scope = frozenset(("right_arm", *profile.ancestors["right_arm"]))
    request = Request(
        "right_arm", 3, res, "scenario", scope, frozenset(profile.ancestors["right_arm"])
    )
    instant = Entry("a1", "right_arm", 3, frozenset(res), "scenario", 0.0, 0.0)
    d = resolve(request, {"right_arm": [instant]}, now=5.0, stopped=False)
    assert (d.kind, d.rule) == ("ignore", "equal_priority_holds")
    lower = Entry("a1", "right_arm", 2, frozenset(res), "scenario", 0.0, 0.0)
    d = resolve(request, {"right_arm": [lower]}, now=5.0, stopped=False)
    assert (d.kind, d.rule, d.cancel) == ("execute", "cancel_lower", (lower,))


def test_newer_delay_supersedes_older_pending_of_higher_priority_than_the_blocker(
    profile: Profile,
) -> None:
    """ "At most one delayed action per agent: a newer one supersedes it" also when the
    pending action outranks the running one it waits for (pose 80 % done, anim waiting):
    the agent's own pending action is not C for a request of at least its priority."""
    pose = _entry(profile, "a1", "right_arm", 2, started=0.0, duration=1.0)
    old = _entry(profile, "a2", "right_arm", 3, started=None)
    d = resolve(
        _request(profile, "right_arm", 3), _holders(pose, old), now=0.9, stopped=False, pending=old
    )
    assert (d.kind, d.waits_for, d.supersedes) == ("delay", pose, old)
    # a lower-priority newcomer still meets the pending action as C
    d = resolve(
        _request(profile, "right_arm", 2), _holders(pose, old), now=0.9, stopped=False, pending=old
    )
    assert (d.kind, d.reason) == ("ignore", "a2")
