"""The paper's Table 3 metrics, computed from a trace alone (SPEC §7).

Nothing here knows which controller produced the trace: the multi-agent forest and the
baseline are measured by the same code, so the comparison is fair. The robot profile
only says how resources group into idle-time channels and which tree is "emotion".

Definitions (``docs/experiment.md`` explains each choice):

- *duration*: first ``speech_start`` → ``done``.
- *actions*: top-level actions (no ``parent``); a composite (``<exh:…>``) is one action,
  its parts are not counted again. An action is *started* when it or one of its parts has
  a ``start`` event.
- *interrupted*: scenario-sourced actions that started and ended in ``cancel`` (an action
  cancelled at the instant it started counts; one cancelled while pending or delayed
  does not).
- *body / emotion*: by the tree of the action's agent; the tree that holds the profile's
  ``facial`` agent is emotion, every other tree is body.
- *default*: an action that returns its agent to the neutral/default state, whoever sent
  it: every ``default``- and ``stop``-sourced action, and any action equal to an agent's
  profile default (``turn:audience``, ``look:listener``, ``facial:neutral``, ...), a pose
  or expression named ``neutral``, or a gaze/turn to the audience or a listener.
  Background actions (``anim:right_arm;slow_splash;1``) are *non-default*: they are
  gestures, not a return to neutral.
- *idle % per channel*: percent of the duration in which no action using one of the
  channel's resources executes. An action with parts counts through its parts (they are
  what moves). Channels: one per resource, except a tree made of a root and leaf
  children without poses or animations (MENTOR-1's emotion: brows + eyes), which is one
  channel named after its root.
- *silent animation*: seconds of the duration in which some action executes while the
  robot is not speaking (before speech, in recorded pauses, after speech end).
- *ignored / delayed*: scenario tags ending in ``ignore`` / with at least one ``delay``;
  *mean delay*: first ``delay`` → ``start`` of the delayed tags that started.
- *cue latency*: mean of ``start − planned_t`` over the scenario tags that started.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mentorguide.experiment.lifecycle import (
    ActionRecord,
    Interval,
    _length,
    _speech_intervals,
    _subtract_merged,
    _window,
    action_records,
    clip,
)
from mentorguide.profile import Profile
from mentorguide.trace import TraceEvent, timed

__all__ = [
    "COUNT_KEYS",
    "INT_KEYS",
    "NEUTRAL",
    "Metrics",
    "compute_metrics",
    "idle_channels",
    "is_default_action",
    "metric_keys",
    "metric_label",
    "metric_sense",
]

NEUTRAL = "neutral"
"""The pose / expression name that means "back to neutral" in every profile."""

_AUDIENCE_TARGETS = frozenset({"audience", "listener"})

COUNT_KEYS: tuple[str, ...] = (
    "duration_s",
    "interrupted",
    "total_actions",
    "body_nondefault",
    "body_default",
    "emotion_nondefault",
    "emotion_default",
)
"""Metric keys that come before the idle-time channels, in Table 3's order."""

INT_KEYS: frozenset[str] = frozenset(
    {
        "interrupted",
        "total_actions",
        "body_nondefault",
        "body_default",
        "emotion_nondefault",
        "emotion_default",
        "ignored",
        "delayed",
        "tags",
    }
)
"""Metric keys that are counts: integers in every output of one run (SPEC §7); a mean
over runs (the experiment's table) is a float."""

_TAIL_KEYS: tuple[str, ...] = (
    "silent_animation_s",
    "ignored",
    "delayed",
    "mean_delay_s",
    "cue_latency_s",
)


def idle_channels(profile: Profile) -> dict[str, tuple[str, ...]]:
    """Idle-time channels of a robot: channel name → the resources it covers.

    One channel per resource, except that a tree consisting of a root without resources
    of its own and leaf children only, none with poses or animations (an expressive
    channel such as MENTOR-1's emotion: brows + eyes), is one channel named after the
    root. Deeper (more articulated) channels
    come first, ties in profile order: MENTOR-1 gives Table 3's right arm, left arm,
    head, carriage, emotion.
    """
    flat_roots: dict[str, tuple[str, ...]] = {}
    for root in profile.roots:
        spec = profile.agent(root)
        kids = profile.children[root]
        if (
            not spec.resources
            and len(kids) > 1
            and all(not profile.children[k] for k in kids)
            and all(not (profile.agent(k).poses or profile.agent(k).animations) for k in kids)
            and len(profile.subtree_resources[root]) > 1
        ):
            flat_roots[root] = tuple(r for k in kids for r in profile.agent(k).resources)
    ranked: dict[str, tuple[int, tuple[str, ...]]] = {}
    for agent in profile.agents:
        root = profile.root_of[agent.name]
        if root in flat_roots:
            ranked.setdefault(root, (0, flat_roots[root]))
            continue
        for r in agent.resources:
            ranked[r] = (len(profile.ancestors[agent.name]), (r,))
    order = sorted(ranked, key=lambda name: -ranked[name][0])  # stable: file order in a tie
    return {name: ranked[name][1] for name in order}


def metric_keys(profile: Profile) -> tuple[str, ...]:
    """Every metric key for this profile, in Table 3's order (plus the added metrics)."""
    idle = tuple(f"idle_{c}_pct" for c in idle_channels(profile))
    return COUNT_KEYS + idle + _TAIL_KEYS


_LABELS: dict[str, str] = {
    "duration_s": "Scenario duration, s",
    "interrupted": "Interrupted actions, pcs",
    "total_actions": "Total actions, pcs",
    "body_nondefault": "Body (non-default) actions, pcs",
    "body_default": "Body (default) actions, pcs",
    "emotion_nondefault": "Emotion (non-default) actions, pcs",
    "emotion_default": "Emotion (default) actions, pcs",
    "silent_animation_s": "Silent animation, s",
    "ignored": "Tags ignored, pcs",
    "delayed": "Tags delayed, pcs",
    "mean_delay_s": "Mean delay of a delayed tag, s",
    "cue_latency_s": "Cue latency (tag → start), s",
}

_SENSE: dict[str, str] = {
    "interrupted": "down",
    "total_actions": "up",
    "body_nondefault": "up",
    "body_default": "up",
    "emotion_nondefault": "up",
    "emotion_default": "up",
}


def metric_label(key: str) -> str:
    """A person's name for a metric key, as Table 3 writes it."""
    if key in _LABELS:
        return _LABELS[key]
    if key.startswith("idle_") and key.endswith("_pct"):
        channel = key[len("idle_") : -len("_pct")].replace("_", " ")
        return f"{channel[:1].upper()}{channel[1:]} idle time, %"
    return key


def metric_sense(key: str) -> str:
    """``"up"`` / ``"down"`` when Table 3 marks the better direction, else ``""``."""
    if key.startswith("idle_"):
        return "down"
    return _SENSE.get(key, "")


def _emotion_root(profile: Profile) -> str | None:
    agent = profile.tag_agent("facial")
    if agent is None or agent not in profile.agent_map:
        return None
    return profile.root_of[agent]


def is_default_action(action: str, source: str, profile: Profile) -> bool:
    """Does this action put its agent back into its default/neutral state?

    ``action`` is the trace's canonical tag without brackets. See the module docstring
    for the rule; it depends only on the action and the profile, so both systems are
    classified alike.
    """
    return _is_default(action, source, profile, _agent_defaults(profile))


def _agent_defaults(profile: Profile) -> frozenset[str]:
    """The agents' profile defaults (``turn:audience``, ...)."""
    return frozenset(a.default for a in profile.agents if a.default is not None)


def _is_default(action: str, source: str, profile: Profile, defaults: frozenset[str]) -> bool:
    """:func:`is_default_action`, with the agents' defaults worked out by the caller."""
    if source in ("default", "stop"):
        return True
    if not action:
        return False
    if action in defaults:
        return True
    kind, _, rest = action.partition(":")
    params = [p.strip() for p in rest.split(";")] if rest else []
    if kind == "pose" and len(params) >= 2:
        spec = profile.agent_map.get(params[0])
        safe = spec.safe_pose if spec is not None else None
        return params[1] == NEUTRAL or (safe is not None and params[1] == safe)
    if kind in ("facial", "brows", "eyes") and params:
        return params[0] == NEUTRAL
    if kind in ("look", "turn") and params:
        return params[0] in _AUDIENCE_TARGETS
    return False


@dataclass(frozen=True, slots=True)
class Metrics:
    """One run's metrics (Table 3 plus the added ones). ``as_dict()`` gives METRIC keys.

    ``idle_pct`` maps each idle channel (see :func:`idle_channels`) to its percentage;
    ``by_source`` counts started top-level actions per source; ``tags`` is the number of
    scenario tags requested.
    """

    duration_s: float
    interrupted: int
    total_actions: int
    body_nondefault: int
    body_default: int
    emotion_nondefault: int
    emotion_default: int
    idle_pct: dict[str, float]
    silent_animation_s: float
    ignored: int
    delayed: int
    mean_delay_s: float
    cue_latency_s: float
    tags: int = 0
    speech_s: float = 0.0
    by_source: dict[str, int] = field(default_factory=dict)

    def idle(self, channel: str) -> float:
        """Idle percentage of one channel (``"right_arm"``, ``"emotion"``, ...)."""
        try:
            return self.idle_pct[channel]
        except KeyError:
            raise KeyError(
                f"no idle channel {channel!r}; this profile has {sorted(self.idle_pct)}"
            ) from None

    def as_dict(self) -> dict[str, float]:
        """The metric values under their METRIC keys, in table order (numbers only)."""
        out: dict[str, float] = {k: _number(k, getattr(self, k)) for k in COUNT_KEYS}
        for channel, pct in self.idle_pct.items():
            out[f"idle_{channel}_pct"] = pct
        for k in _TAIL_KEYS:
            out[k] = _number(k, getattr(self, k))
        return out

    def to_json(self) -> dict[str, Any]:
        """``as_dict()`` plus the extra counts, for ``--json`` output."""
        out: dict[str, Any] = dict(self.as_dict())
        out["tags"] = self.tags
        out["speech_s"] = self.speech_s
        out["by_source"] = dict(self.by_source)
        return out


def _number(key: str, value: float) -> float:
    """A count as an ``int`` (``"interrupted": 0``, never ``0.0``), anything else a float."""
    return int(value) if key in INT_KEYS else float(value)


def _execution_intervals(
    records: Sequence[ActionRecord], until: float
) -> list[tuple[ActionRecord, Interval]]:
    """(record, when it executed) for every action that moves something itself."""
    by_id = {r.action_id: r for r in records}
    out: list[tuple[ActionRecord, Interval]] = []
    for r in records:
        if any(by_id[p].started for p in r.parts):
            continue  # a composite counts through its parts
        iv = r.interval(until)
        if iv is not None:
            out.append((r, iv))
    return out


def _mean(values: Sequence[float]) -> float:
    return sum(values) / len(values) if values else 0.0


def compute_metrics(
    events: Sequence[TraceEvent],
    profile: Profile,
    *,
    channels: Mapping[str, Sequence[str]] | None = None,
) -> Metrics:
    """All metrics of one scenario run from its trace events.

    ``channels`` overrides the idle-time channels (name → resources); by default they
    come from the profile (:func:`idle_channels`). A header record is skipped.
    """
    events = timed(events)
    window = _window(events)
    t0, t1 = window
    duration = t1 - t0
    records = action_records(events)
    by_id = {r.action_id: r for r in records}
    top = [r for r in records if r.parent is None or r.parent not in by_id]

    def started(r: ActionRecord) -> bool:
        return r.started or any(by_id[p].started for p in r.parts)

    emotion_root = _emotion_root(profile)
    defaults = _agent_defaults(profile)
    root_of = profile.root_of
    counts: Counter[str] = Counter()
    by_source: Counter[str] = Counter()
    for r in top:
        if not started(r):
            continue
        kind = r.kind
        if kind == "pause":
            continue
        by_source[r.source] += 1
        root = root_of.get(r.agent or "", None)
        if root is None and kind in ("facial", "brows", "eyes"):
            root = emotion_root
        group = "emotion" if root is not None and root == emotion_root else "body"
        dflt = "default" if _is_default(r.action, r.source, profile, defaults) else "nondefault"
        counts[f"{group}_{dflt}"] += 1

    scenario = [r for r in top if r.source == "scenario" and r.kind != "pause"]
    interrupted = sum(1 for r in scenario if started(r) and r.outcome == "cancel")
    ignored = sum(1 for r in scenario if r.outcome == "ignore")
    delayed_recs = [r for r in scenario if r.delays]
    delays = [s - r.delays[0] for r in delayed_recs if (s := _first_start(r, by_id)) is not None]
    latencies = [
        s - r.tag_t
        for r in scenario
        if r.tag_t is not None and (s := _first_start(r, by_id)) is not None
    ]

    executing = _execution_intervals(records, t1)
    chans = dict(channels) if channels is not None else idle_channels(profile)
    idle: dict[str, float] = {}
    for name, res in chans.items():
        wanted = set(res)
        busy = clip((iv for r, iv in executing if not wanted.isdisjoint(r.resources)), window)
        idle[name] = 100.0 * (1.0 - _length(busy) / duration) if duration > 0 else 100.0

    # clip merges: what it gives is its own union, measured and subtracted as it is
    speaking = clip(_speech_intervals(events), window)
    anything = clip((iv for _, iv in executing), window)
    silent = _length(_subtract_merged(anything, speaking))

    return Metrics(
        duration_s=duration,
        interrupted=interrupted,
        total_actions=sum(counts.values()),
        body_nondefault=counts["body_nondefault"],
        body_default=counts["body_default"],
        emotion_nondefault=counts["emotion_nondefault"],
        emotion_default=counts["emotion_default"],
        idle_pct=idle,
        silent_animation_s=silent,
        ignored=ignored,
        delayed=len(delayed_recs),
        mean_delay_s=_mean(delays),
        cue_latency_s=_mean(latencies),
        tags=len(scenario),
        speech_s=_length(speaking),
        by_source=dict(by_source),
    )


def _first_start(r: ActionRecord, by_id: Mapping[str, ActionRecord]) -> float | None:
    times = [t for t in (r.start_t, *(by_id[p].start_t for p in r.parts)) if t is not None]
    return min(times) if times else None
