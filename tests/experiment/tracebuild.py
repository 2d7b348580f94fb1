"""A tiny builder of hand-made traces for the experiment tests (known answers)."""

from __future__ import annotations

from typing import Any

from mentorguide.trace import TraceEvent

__all__ = ["TraceBuilder"]

_AGENT_OF = {
    "facial": "emotion",
    "brows": "brows",
    "eyes": "eyes",
    "look": "head",
    "turn": "carriage",
    "exh": "android",
}
_RES_OF = {
    "emotion": ["brows", "eyes"],
    "brows": ["brows"],
    "eyes": ["eyes"],
    "head": ["head"],
    "carriage": ["carriage"],
    "right_arm": ["right_arm"],
    "left_arm": ["left_arm"],
    "both_arms": ["right_arm", "left_arm"],
    "head_and_arms": ["head", "right_arm", "left_arm"],
    "android": ["carriage", "head", "right_arm", "left_arm"],
}


class TraceBuilder:
    """Append SPEC §7 events; agent and resources are inferred for MENTOR-1 tags."""

    def __init__(self) -> None:
        self.events: list[TraceEvent] = []
        self._n = 0

    def ev(self, t: float, event: str, **fields: Any) -> TraceBuilder:
        self.events.append(
            {"t": t, "event": event, **{k: v for k, v in fields.items() if v is not None}}
        )
        return self

    def request(
        self,
        t: float,
        action: str,
        *,
        source: str = "scenario",
        aid: str | None = None,
        parent: str | None = None,
        planned_t: float | None = None,
        resources: list[str] | None = None,
        agent: str | None = None,
        priority: int = 2,
    ) -> str:
        self._n += 1
        aid = aid or f"a{self._n}"
        kind, _, rest = action.partition(":")
        if agent is None:
            agent = _AGENT_OF.get(kind) or rest.split(";")[0]
        self.ev(
            t,
            "request",
            action_id=aid,
            action=action,
            agent=agent,
            source=source,
            priority=priority,
            resources=resources if resources is not None else _RES_OF[agent],
            parent=parent,
            planned_t=planned_t if planned_t is not None else (t if source == "scenario" else None),
            offset=0 if source == "scenario" and parent is None else None,
        )
        return aid

    def run(
        self,
        t0: float,
        t1: float,
        action: str,
        *,
        end: str = "complete",
        by: str | None = None,
        start: float | None = None,
        **kw: Any,
    ) -> str:
        """Request at ``t0``, start at ``start`` (default ``t0``), end at ``t1``."""
        aid = self.request(t0, action, **kw)
        self.ev(t0 if start is None else start, "start", action_id=aid)
        self.ev(t1, end, action_id=aid, by=by)
        return aid

    def sorted(self) -> list[TraceEvent]:
        return sorted(self.events, key=lambda e: e["t"])
