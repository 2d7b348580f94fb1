"""The robot profile as typed data (pydantic), with the tree lookups control code needs.

A :class:`Profile` is built by :func:`mentorguide.profile.loader.load_profile` from a TOML
file; it is immutable, and its derived tables (ancestors, subtree resources, …) are
computed once at load time so that conflict resolution does no tree walks.
"""

from __future__ import annotations

from functools import cached_property
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat

__all__ = [
    "MAX_SECONDS",
    "AgentSpec",
    "ControlSettings",
    "Priorities",
    "Profile",
    "TagSpec",
]


MAX_SECONDS = 3600.0
"""The longest duration or delay a profile may give (an hour: longer is a typo)."""

_Seconds = Annotated[float, Field(gt=0.0, le=MAX_SECONDS)]
"""A duration or delay: finite, > 0 and at most :data:`MAX_SECONDS`."""


class _Frozen(BaseModel):
    # inf and nan are refused in every float (was: duration = inf loaded, then OverflowError)
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, defer_build=True)


class Priorities(_Frozen):
    """Fixed priority levels (SPEC §3): none −1, default 0, background 1, safety on top."""

    none: int = -1
    default: int = 0
    background: int = 1
    safety: int = 100


class ControlSettings(_Frozen):
    """Knobs of the conflict policy and the actuator deadline."""

    delay_threshold: float = Field(default=0.75, gt=0.0, le=1.0)
    timeout_factor: float = Field(default=2.0, ge=1.0, le=100.0)
    timeout_margin: float = Field(default=1.0, ge=0.0, le=MAX_SECONDS)
    same_instant: Literal["together", "sequential"] = "together"
    """Requests at one clock instant: decided together, highest priority first (SPEC §4
    rule 6), or one by one in arrival order (``sequential``, the paper's, for ablation)."""


class TagSpec(_Frozen):
    """One tag type: its base priority, the agent it acts on, durations and values."""

    priority: int
    agent: str | None = None
    duration: _Seconds | None = None
    values: tuple[str, ...] = ()
    speed_deg_s: PositiveFloat | None = None
    min_duration: Annotated[float, Field(ge=0.0, le=MAX_SECONDS)] | None = None
    point_duration: _Seconds | None = None
    pointing_arms: dict[str, str] = Field(default_factory=dict)


class AgentSpec(_Frozen):
    """One agent of the forest, as written in the profile."""

    name: str
    parent: str | None = None
    description: str = ""
    resources: tuple[str, ...] = ()
    poses: tuple[str, ...] = ()
    animations: dict[str, _Seconds] = Field(default_factory=dict)
    default: str | None = None
    default_delay: _Seconds | None = None
    default_duration: _Seconds | None = None
    background: tuple[str, ...] = ()
    background_delay: _Seconds | None = None
    safe_pose: str | None = None
    safe_state: str | None = None

    @property
    def safe_action(self) -> str | None:
        """The action a stop sends this agent to (SPEC §5), as a tag without brackets:
        ``safe_state`` (``turn:audience``, ``facial:neutral``), else the ``safe_pose``
        as ``pose:AGENT;NAME``; ``None`` when the agent has no safe state."""
        if self.safe_state is not None:
            return self.safe_state
        if self.safe_pose is not None:
            return f"pose:{self.name};{self.safe_pose}"
        return None


class Profile(_Frozen):
    """A robot: its agents, their tree and resources, the action catalog and priorities."""

    name: str
    description: str = ""
    source: str = "<memory>"
    priorities: Priorities = Field(default_factory=Priorities)
    control: ControlSettings = Field(default_factory=ControlSettings)
    tags: dict[str, TagSpec]
    agents: tuple[AgentSpec, ...]
    synonyms: dict[str, str] = Field(default_factory=dict)

    def with_control(self, **changes: object) -> Profile:
        """This robot with ``[control]`` settings changed (run flags such as
        ``--same-instant sequential``); the values are validated as in a profile file."""
        control = ControlSettings.model_validate({**self.control.model_dump(), **changes})
        return self.model_copy(update={"control": control})

    # ------------------------------------------------------------------ lookups

    @cached_property
    def agent_map(self) -> dict[str, AgentSpec]:
        return {a.name: a for a in self.agents}

    def agent(self, name: str) -> AgentSpec:
        return self.agent_map[name]

    @cached_property
    def children(self) -> dict[str, tuple[str, ...]]:
        kids: dict[str, list[str]] = {a.name: [] for a in self.agents}
        for a in self.agents:
            if a.parent is not None:
                kids[a.parent].append(a.name)
        return {k: tuple(v) for k, v in kids.items()}

    @cached_property
    def roots(self) -> tuple[str, ...]:
        """Tree roots, in file order (MENTOR-1: android, emotion)."""
        return tuple(a.name for a in self.agents if a.parent is None)

    @cached_property
    def ancestors(self) -> dict[str, tuple[str, ...]]:
        """Each agent's ancestors, nearest first."""
        out: dict[str, tuple[str, ...]] = {}
        for a in self.agents:
            chain: list[str] = []
            p = a.parent
            while p is not None:
                chain.append(p)
                p = self.agent_map[p].parent
            out[a.name] = tuple(chain)
        return out

    @cached_property
    def descendants(self) -> dict[str, tuple[str, ...]]:
        """Each agent's descendants, depth first."""
        out: dict[str, tuple[str, ...]] = {}
        for a in self.agents:  # iterative pre-order walk: no recursion limit to hit
            acc: list[str] = []
            stack = list(reversed(self.children[a.name]))
            while stack:
                c = stack.pop()
                acc.append(c)
                stack.extend(reversed(self.children[c]))
            out[a.name] = tuple(acc)
        return out

    @cached_property
    def subtree_resources(self) -> dict[str, frozenset[str]]:
        """All resources owned by an agent and its descendants."""
        out: dict[str, frozenset[str]] = {}
        for a in self.agents:
            res = set(a.resources)
            for d in self.descendants[a.name]:
                res.update(self.agent_map[d].resources)
            out[a.name] = frozenset(res)
        return out

    @cached_property
    def resources(self) -> tuple[str, ...]:
        """Every physical resource, in file order."""
        return tuple(r for a in self.agents for r in a.resources)

    @cached_property
    def root_of(self) -> dict[str, str]:
        return {a: (self.ancestors[a][-1] if self.ancestors[a] else a) for a in self.agent_map}

    def tag_agent(self, tag_type: str) -> str | None:
        """The agent a tag type acts on, when the tag does not name one."""
        spec = self.tags.get(tag_type)
        return spec.agent if spec is not None else None

    def priority_of(self, tag_type: str) -> int:
        return self.tags[tag_type].priority

    @cached_property
    def pose_agents(self) -> tuple[str, ...]:
        """Agents that accept ``pose``/``anim`` tags (they have a catalog)."""
        return tuple(a.name for a in self.agents if a.poses or a.animations)

    def animation_duration(self, agent: str, name: str) -> float:
        return self.agent_map[agent].animations[name]
