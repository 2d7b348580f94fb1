"""What a scenario run did, counted from its trace alone: the player's closing summary.

These are the counts a person wants after ``mentorguide play`` or ``demo`` (actions
run, ignored, delayed, interrupted, ...). The experiment's full metrics (idle time,
silent animation, …) live in :mod:`mentorguide.experiment`. The counts are defined as
the metrics define them (docs/experiment.md), so the summary and ``mentorguide metrics``
on the same trace say the same: an action is a top-level action (a composite such as
``<exh:…>`` counts once, its parts are not counted again), a pause is not an action.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["PlaySummary", "summarize"]


@dataclass(frozen=True, slots=True)
class PlaySummary:
    """Counts over one trace, of top-level actions (the metrics' definition: a
    composite's parts are not counted again, pauses not at all). ``interrupted``:
    scenario actions cancelled after they started; ``cue_latency_*``: seconds from a
    tag's planned speech time to its start."""

    duration: float = 0.0
    tags: int = 0
    started: int = 0
    completed: int = 0
    ignored: int = 0
    delayed: int = 0
    interrupted: int = 0
    failed: int = 0
    delegated: int = 0
    defaults: int = 0
    background: int = 0
    safe_moves: int = 0
    cue_latency_mean: float | None = None
    cue_latency_max: float | None = None
    ignore_reasons: Mapping[str, int] = field(default_factory=dict)

    @property
    def from_tags(self) -> int:
        """Actions started for scenario tags (a composite once)."""
        return self.started - self.defaults - self.background - self.safe_moves

    def lines(self) -> list[str]:
        """The summary as short lines for a terminal."""
        out = [
            f"scenario duration  {self.duration:7.2f} s",
            f"tags sent          {self.tags:7d}",
            f"actions run        {self.started:7d}   ({self.from_tags} from tags, {self.defaults} default, "
            f"{self.background} background, {self.safe_moves} safe-state)",
            f"ignored            {self.ignored:7d}" + _reasons(self.ignore_reasons),
            f"delayed            {self.delayed:7d}",
            f"interrupted        {self.interrupted:7d}",
        ]
        if self.failed:
            out.append(f"failed             {self.failed:7d}")
        if self.delegated:
            out.append(f"delegated          {self.delegated:7d}")
        if self.cue_latency_mean is not None and self.cue_latency_max is not None:
            out.append(
                f"cue latency        {self.cue_latency_mean * 1000:7.1f} ms mean, "
                f"{self.cue_latency_max * 1000:.1f} ms max (tag time → start)"
            )
        return out


def _reasons(reasons: Mapping[str, int]) -> str:
    if not reasons:
        return ""
    parts = ", ".join(f"{k} {v}" for k, v in sorted(reasons.items(), key=lambda kv: -kv[1]))
    return f"   ({parts})"


def _short_reason(reason: Any) -> str:
    text = str(reason or "unknown")
    for sep in (":", " "):
        if sep in text:
            text = text.split(sep, 1)[0]
    return text


_COUNTED = frozenset(
    {
        "speech_start",
        "done",
        "request",
        "start",
        "complete",
        "ignore",
        "delay",
        "cancel",
        "fail",
        "delegate",
    }
)
"""The events :func:`summarize` counts; it skips every other one."""


def summarize(events: Iterable[Mapping[str, Any]]) -> PlaySummary:
    """Count a trace's scenario actions and outcomes."""
    start_t: float | None = None
    done_t: float | None = None
    planned: dict[str, float] = {}
    started_ids: set[str] = set()
    tags = started = completed = ignored = delayed = interrupted = failed = 0
    delegated = defaults = background = safe_moves = 0
    latencies: list[float] = []
    reasons: dict[str, int] = {}
    for e in events:
        kind = e.get("event")
        if kind not in _COUNTED:  # speech marks, progress, ...: nothing to count
            continue
        if e.get("parent") is not None:
            continue  # a part counts with its composite
        action = e.get("action")
        if action is not None and str(action).startswith("pause:"):
            continue  # a pause is no action
        # (the kinds most frequent first)
        if kind == "start":
            started += 1
            source = e.get("source")
            if source == "default":
                defaults += 1
            elif source == "background":
                background += 1
            elif source == "stop":
                safe_moves += 1
            action_id = e.get("action_id")
            if action_id is not None:
                started_ids.add(action_id)
                if action_id in planned:
                    latencies.append(float(e["t"]) - planned[action_id])
        elif kind == "request":
            if e.get("source") == "scenario":
                tags += 1
                action_id = e.get("action_id")
                if action_id is not None and e.get("planned_t") is not None:
                    planned[action_id] = float(e["planned_t"])
        elif kind == "complete":
            completed += 1
        elif kind == "speech_start":
            if start_t is None:
                start_t = float(e["t"])
        elif kind == "done":
            done_t = float(e["t"])
        elif kind == "ignore":
            if e.get("source") == "scenario":
                ignored += 1
                key = str(e.get("rule") or _short_reason(e.get("reason")))
                reasons[key] = reasons.get(key, 0) + 1
        elif kind == "delay":
            if e.get("source") == "scenario":
                delayed += 1
        elif kind == "cancel":
            if e.get("source") == "scenario" and e.get("action_id") in started_ids:
                interrupted += 1
        elif kind == "fail":
            failed += 1
        elif kind == "delegate":
            delegated += 1
    duration = (done_t - start_t) if start_t is not None and done_t is not None else 0.0
    return PlaySummary(
        duration=max(0.0, duration),
        tags=tags,
        started=started,
        completed=completed,
        ignored=ignored,
        delayed=delayed,
        interrupted=interrupted,
        failed=failed,
        delegated=delegated,
        defaults=defaults,
        background=background,
        safe_moves=safe_moves,
        cue_latency_mean=sum(latencies) / len(latencies) if latencies else None,
        cue_latency_max=max(latencies) if latencies else None,
        ignore_reasons=reasons,
    )
