"""The tagging prompt's action list, generated from the robot profile (never hand-copied).

A new robot is a new profile: its tag types, their values and priorities, its agents'
poses and animations with durations and descriptions all come from
:class:`~mentorguide.profile.Profile`, so the LLM is told exactly what this robot can
do. Each entry says whether the action is instant (place it right before its word) or
long (place it earlier), and gives an example tag built from the catalog itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from mentorguide.language.actions import format_number
from mentorguide.profile import Profile

__all__ = [
    "INSTANT_SECONDS",
    "action_duration",
    "default_tags",
    "render_catalog",
    "render_defaults",
]

INSTANT_SECONDS = 1.0
"""Actions shorter than this are *instant*: they go right before their word."""


_SIGNATURES = {
    "pose": "AGENT;NAME",
    "anim": "AGENT;NAME;TIMES",
    "look": "TARGET",
    "turn": "TARGET",
    "exh": "EXHIBIT",
    "pause": "SECONDS",
}


def action_duration(
    profile: Profile, tag_type: str, agent: str | None = None, name: str = ""
) -> float:
    """The nominal duration of one action, from the profile (0 when it has none)."""
    spec = profile.tags.get(tag_type)
    if tag_type == "anim" and agent is not None:
        return profile.agent_map[agent].animations.get(name, 0.0)
    if spec is None:
        return 0.0
    if spec.duration is not None:
        return spec.duration
    if spec.point_duration is not None:
        return spec.point_duration
    if spec.speed_deg_s is not None:
        return 90.0 / spec.speed_deg_s  # a typical quarter turn
    return 0.0


def _kind(words: Mapping[str, str], seconds: float) -> str:
    return words["catalog.instant"] if seconds < INSTANT_SECONDS else words["catalog.long"]


def render_catalog(
    profile: Profile, words: Mapping[str, str], exhibit_ids: Sequence[str] = ()
) -> str:
    """The list of actions for the tagging prompt, in the words of one language."""
    lines: list[str] = []
    example_exhibit = exhibit_ids[0] if exhibit_ids else "EXHIBIT_ID"
    for tag_type, spec in profile.tags.items():
        meaning = words.get(f"catalog.meaning.{tag_type}", tag_type)
        signature = _SIGNATURES.get(tag_type, "VALUE" if spec.values else "...")
        head = (
            f"- <{tag_type}:{signature}> — {meaning}; {words['catalog.priority']} {spec.priority}"
        )
        if tag_type in ("pose", "anim"):
            lines.append(head)
            for agent in profile.agents:
                if not (agent.poses or agent.animations):
                    continue
                desc = f" ({agent.description.rstrip('.')})" if agent.description else ""
                lines.append(f"  - {words['catalog.agent']} {agent.name}{desc}:")
                if tag_type == "pose" and agent.poses:
                    lines.append(f"    {words['catalog.poses']}: {', '.join(agent.poses)}")
                    pose_s = action_duration(profile, "pose")
                    lines.append(
                        f"    {words['catalog.example']}: <pose:{agent.name};{agent.poses[0]}> "
                        f"({_kind(words, pose_s)})"
                    )
                if tag_type == "anim" and agent.animations:
                    items = ", ".join(
                        f"{n} {format_number(s)}" for n, s in agent.animations.items()
                    )
                    lines.append(f"    {words['catalog.animations']}: {items}")
                    first, seconds = next(iter(agent.animations.items()))
                    lines.append(
                        f"    {words['catalog.example']}: <anim:{agent.name};{first};1> "
                        f"({_kind(words, seconds)})"
                    )
            continue
        seconds = action_duration(profile, tag_type)
        timing = f"{words['catalog.duration']} ~{format_number(seconds)} s, {_kind(words, seconds)}"
        if spec.values:
            lines.append(f"{head}; {timing}")
            lines.append(f"  {words['catalog.values']}: {', '.join(spec.values)}")
            lines.append(
                f"  {words['catalog.example']}: <{tag_type}:{spec.values[1 % len(spec.values)]}>"
            )
        else:
            targets = words.get(f"catalog.targets.{tag_type}", "")
            example = {
                "look": "listener",
                "turn": "audience",
                "exh": example_exhibit,
                "pause": "0.5",
            }.get(tag_type, "...")
            lines.append(f"{head}; {timing}")
            if targets:
                lines.append(f"  {words['catalog.values']}: {targets}")
            lines.append(f"  {words['catalog.example']}: <{tag_type}:{example}>")
    if "pause" not in profile.tags:
        lines.append(
            f"- <pause:SECONDS> — {words['catalog.meaning.pause']} "
            f"({words['catalog.targets.pause']}); {words['catalog.example']}: <pause:0.5>"
        )
    return "\n".join(lines)


def default_tags(profile: Profile) -> tuple[str, ...]:
    """Every agent's default behaviour as an explicit tag (``<turn:audience>``, …), in
    profile order: the baseline format places them as ordinary tags (SPEC §6)."""
    seen: list[str] = []
    for agent in profile.agents:
        if agent.default is not None:
            tag = f"<{agent.default}>"
            if tag not in seen:
                seen.append(tag)
    return tuple(seen)


def render_defaults(profile: Profile) -> str:
    """The baseline prompt's list of default behaviours: one ``- <tag> (agent)`` a line."""
    lines = []
    for agent in profile.agents:
        if agent.default is not None:
            lines.append(f"- <{agent.default}> ({agent.name})")
    return "\n".join(lines)
