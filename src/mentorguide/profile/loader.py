"""Load a robot profile from TOML, with errors that name the file, the key and the fix."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from mentorguide._files import check_regular_file, decode_utf8
from mentorguide.errors import ProfileError
from mentorguide.profile.model import Profile

__all__ = ["BUNDLED_PROFILES", "MAX_AGENT_DEPTH", "load_profile", "parse_toml", "profile_from_dict"]

MAX_AGENT_DEPTH = 32
"""The deepest agent tree a profile may have (MENTOR-1: 4 levels); deeper is refused."""

BUNDLED_PROFILES: tuple[str, ...] = ("mentor1",)
"""Profiles shipped with the package, loadable by name."""


def load_profile(source: str | Path = "mentor1") -> Profile:
    """Load a profile by bundled name (``"mentor1"``) or from a TOML file path."""
    text: str
    label: str
    if isinstance(source, str) and source in BUNDLED_PROFILES:
        label = f"{source}.toml"
        # beside this module, as importlib.resources.files would find it (its import and
        # the file reader, zipfile and tempfile are 1 % of a lint)
        text = Path(__file__).with_name(label).read_text(encoding="utf-8")
    else:
        path = Path(source)
        label = str(path)
        if not path.exists():
            raise ProfileError(
                f"profile {label}: file not found; give a path to a TOML profile or one of "
                f"the bundled names: {', '.join(BUNDLED_PROFILES)}"
            )
        check_regular_file(path, what="TOML profile file", error=ProfileError)
        text = decode_utf8(
            path.read_bytes(), f"profile {label}", what="TOML profile", error=ProfileError
        )
    return profile_from_dict(parse_toml(text, f"profile {label}"), source=label)


def parse_toml(text: str, where: str) -> dict[str, Any]:
    """TOML text → data; a syntax error or a too deep nesting is a ProfileError at ``where``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{where}: not valid TOML: {exc}") from exc
    except RecursionError:
        raise ProfileError(
            f"{where}: arrays or tables nested too deeply to read; a profile, tour or meta "
            f"file needs a few levels at most"
        ) from None


def profile_from_dict(data: dict[str, Any], *, source: str = "<memory>") -> Profile:
    """Build and check a profile from parsed TOML (the layout of ``mentor1.toml``)."""
    robot = data.get("robot", {})
    if not isinstance(robot, dict) or "name" not in robot:
        raise ProfileError(f"profile {source}: [robot] needs a 'name' (e.g. name = \"MENTOR-1\")")
    agents = data.get("agent")
    if not isinstance(agents, list) or not agents:
        raise ProfileError(
            f"profile {source}: no [[agent]] entries; a robot needs at least one agent"
        )
    payload = {
        "name": robot["name"],
        "description": robot.get("description", ""),
        "source": source,
        "priorities": data.get("priorities", {}),
        "control": data.get("control", {}),
        "tags": data.get("tags", {}),
        "agents": agents,
        "synonyms": data.get("synonyms", {}),
    }
    try:
        profile = Profile.model_validate(payload)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise ProfileError(
            f"profile {source}: {_key_path(first['loc'], agents)}: {first['msg']} "
            f"(got {_shown(first.get('input'))})"
        ) from exc
    except RecursionError:
        raise ProfileError(f"profile {source}: values nested too deeply") from None
    _check(profile)
    return profile


def _shown(value: object) -> str:
    """A short repr of an offending value (a 1 MB string is not echoed)."""
    try:
        text = repr(value)
    except RecursionError:
        return "a value nested too deeply"
    return text if len(text) <= 80 else text[:79] + f"… ({len(text)} characters)"


def _key_path(loc: tuple[int | str, ...], agents: list[Any]) -> str:
    parts = list(loc)
    if len(parts) >= 2 and parts[0] == "agents" and isinstance(parts[1], int):
        idx = parts[1]
        name = agents[idx].get("name", f"#{idx + 1}") if idx < len(agents) else f"#{idx + 1}"
        rest = ".".join(str(p) for p in parts[2:])
        return f"agent '{name}'" + (f", key '{rest}'" if rest else "")
    return "key '" + ".".join(str(p) for p in parts) + "'"


def _check(p: Profile) -> None:
    src = p.source
    seen: set[str] = set()
    for a in p.agents:
        if a.name in seen:
            raise ProfileError(
                f"profile {src}: agent '{a.name}' is defined twice; rename one of the [[agent]] entries"
            )
        seen.add(a.name)
    for a in p.agents:
        if a.parent is not None and a.parent not in seen:
            raise ProfileError(
                f"profile {src}: agent '{a.name}', key 'parent': unknown agent '{a.parent}'; "
                f"expected one of {sorted(seen)}"
            )
    _check_tree(p)
    owners: dict[str, str] = {}
    for a in p.agents:
        if a.resources and p.children[a.name]:
            raise ProfileError(
                f"profile {src}: agent '{a.name}', key 'resources': only leaf agents own resources "
                f"(it has children {list(p.children[a.name])}); move them to a leaf"
            )
        for r in a.resources:
            if r in owners:
                raise ProfileError(
                    f"profile {src}: agent '{a.name}', key 'resources': '{r}' is already owned by "
                    f"'{owners[r]}'; each resource has one owner"
                )
            owners[r] = a.name
    for tag, spec in p.tags.items():
        if spec.agent is not None and spec.agent not in seen:
            raise ProfileError(
                f"profile {src}: key 'tags.{tag}.agent': unknown agent '{spec.agent}'; "
                f"expected one of {sorted(seen)}"
            )
        for side, arm in spec.pointing_arms.items():
            if arm not in seen:
                raise ProfileError(
                    f"profile {src}: key 'tags.{tag}.pointing_arms.{side}': unknown agent '{arm}'"
                )
    for a in p.agents:
        if a.default is not None:
            _check_action_text(p, a.name, "default", a.default)
            if a.default_delay is None:
                raise ProfileError(
                    f"profile {src}: agent '{a.name}': a default needs 'default_delay' (seconds)"
                )
        for i, text in enumerate(a.background):
            _check_action_text(p, a.name, f"background[{i}]", text)
        if a.background and a.background_delay is None:
            raise ProfileError(
                f"profile {src}: agent '{a.name}': a background list needs 'background_delay' (seconds)"
            )
        if a.safe_pose is not None and a.safe_pose not in a.poses:
            raise ProfileError(
                f"profile {src}: agent '{a.name}', key 'safe_pose': '{a.safe_pose}' is not one of its "
                f"poses {list(a.poses)}"
            )
        if a.safe_state is not None:
            _check_safe_state(p, a.name, a.safe_state, has_pose=a.safe_pose is not None)
    for s, target in p.synonyms.items():
        if target not in seen:
            raise ProfileError(f"profile {src}: key 'synonyms.{s}': unknown agent '{target}'")


def _check_tree(p: Profile) -> None:
    """No parent loops, no tree deeper than MAX_AGENT_DEPTH; linear time, no recursion."""
    parent = {a.name: a.parent for a in p.agents}
    depth: dict[str, int] = {}
    for a in p.agents:
        chain: list[str] = []
        on_chain: set[str] = set()
        node: str | None = a.name
        while node is not None and node not in depth:
            if node in on_chain:
                raise ProfileError(
                    f"profile {p.source}: agent '{node}', key 'parent': the parent chain loops "
                    f"back to '{node}'; a profile is a forest, so one agent in the loop needs "
                    f"no parent"
                )
            chain.append(node)
            on_chain.add(node)
            node = parent[node]
        base = depth[node] if node is not None else 0
        for offset, name in enumerate(reversed(chain), start=1):
            depth[name] = base + offset
        if depth[a.name] > MAX_AGENT_DEPTH:
            raise ProfileError(
                f"profile {p.source}: agent '{a.name}' is {depth[a.name]} levels deep; an agent "
                f"tree may be at most {MAX_AGENT_DEPTH} levels deep (MENTOR-1 has 4): give the "
                f"agents fewer levels of parents"
            )


def _check_safe_state(p: Profile, agent: str, text: str, *, has_pose: bool) -> None:
    """A ``safe_state`` is one action of this very agent, and not given twice."""
    where = f"profile {p.source}: agent '{agent}', key 'safe_state'"
    if has_pose:
        raise ProfileError(
            f"{where}: give 'safe_pose' or 'safe_state', not both "
            f'(safe_pose = "NAME" is safe_state = "pose:{agent};NAME")'
        )
    _check_action_text(p, agent, "safe_state", text)
    type_, _, rest = text.partition(":")
    acts_on = rest.split(";")[0].strip() if type_ in ("pose", "anim") else p.tags[type_].agent
    if acts_on != agent:
        raise ProfileError(
            f"{where}: {text!r} acts on '{acts_on}', not on '{agent}'; a safe state is an "
            f"action of the agent itself (put it on agent '{acts_on}')"
        )


def _check_action_text(p: Profile, agent: str, key: str, text: str) -> None:
    """Check a ``type:param;param`` action written in the profile (defaults, background)."""
    where = f"profile {p.source}: agent '{agent}', key '{key}'"
    type_, _, rest = text.partition(":")
    params = [x.strip() for x in rest.split(";")] if rest else []
    if type_ not in p.tags:
        raise ProfileError(
            f"{where}: unknown tag type '{type_}' in {text!r}; known: {sorted(p.tags)}"
        )
    if type_ in ("pose", "anim"):
        if len(params) < 2:
            raise ProfileError(f"{where}: {text!r} needs AGENT;NAME")
        target, name = params[0], params[1]
        if target not in p.agent_map:
            raise ProfileError(f"{where}: {text!r} names unknown agent '{target}'")
        catalog = (
            p.agent_map[target].poses if type_ == "pose" else tuple(p.agent_map[target].animations)
        )
        if name not in catalog:
            raise ProfileError(
                f"{where}: {text!r}: agent '{target}' has no {type_} '{name}'; it has {list(catalog)}"
            )
    else:
        values = p.tags[type_].values
        if values and (not params or params[0] not in values):
            raise ProfileError(f"{where}: {text!r}: expected one of {list(values)}")
