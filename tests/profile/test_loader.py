"""The MENTOR-1 profile ships complete, and broken profiles fail with the place and the fix."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from mentorguide.errors import ProfileError
from mentorguide.profile import Profile, load_profile, profile_from_dict

SPEC_CATALOG: dict[str, tuple[list[str], dict[str, float]]] = {
    "right_arm": (
        ["neutral", "attention", "right", "raised", "on_heart", "open_palm", "thinking"],
        {
            "wave": 2.0,
            "show_space": 2.5,
            "slow_splash": 2.2,
            "scratch_myself": 2.8,
            "point_self": 1.6,
            "beckon": 2.0,
            "count_on_fingers": 3.0,
        },
    ),
    "both_arms": (
        ["neutral", "open_arms", "hands_together", "akimbo"],
        {"stretch_both_ways": 3.0, "shrug": 1.5, "clap": 1.8, "open_palms": 1.6},
    ),
    "head_and_arms": (["neutral", "proud", "frightened", "speaker"], {"bow": 2.5}),
    "head": (
        ["neutral", "tilt_left", "tilt_right", "down", "up"],
        {"nodding": 0.8, "head_shake": 1.0, "look_around": 2.4, "tilt": 1.2},
    ),
}
SPEC_CATALOG["left_arm"] = SPEC_CATALOG["right_arm"]


def _raw() -> dict[str, Any]:
    text = resources.files("mentorguide.profile").joinpath("mentor1.toml").read_text("utf-8")
    return tomllib.loads(text)


def test_mentor1_has_every_spec_catalog_name(profile: Profile) -> None:
    for agent, (poses, animations) in SPEC_CATALOG.items():
        spec = profile.agent(agent)
        assert set(poses) <= set(spec.poses), agent
        for name, seconds in animations.items():
            assert spec.animations[name] == seconds, (agent, name)
    assert set(profile.tags["facial"].values) == {
        "neutral",
        "joy",
        "sad",
        "angry",
        "question",
        "surprise",
        "fear",
        "interest",
        "sly",
    }
    assert set(profile.tags["brows"].values) == {
        "neutral",
        "up",
        "down",
        "frown",
        "raised_left",
        "raised_right",
    }
    assert set(profile.tags["eyes"].values) == {"neutral", "warm", "cold", "bright", "dim"}


def test_mentor1_forest_matches_spec(profile: Profile) -> None:
    assert profile.roots == ("android", "emotion")
    assert profile.ancestors["right_arm"] == ("both_arms", "head_and_arms", "android")
    assert profile.subtree_resources["android"] == {"carriage", "head", "right_arm", "left_arm"}
    assert profile.subtree_resources["emotion"] == {"brows", "eyes"}
    assert profile.subtree_resources["both_arms"] == {"right_arm", "left_arm"}
    assert profile.tags["exh"].priority == 4 and profile.tags["anim"].priority == 3
    assert profile.agent("right_arm").background_delay == 25.0
    assert profile.agent("left_arm").background_delay == 18.0


def test_load_by_path_equals_bundled(tmp_path: Path) -> None:
    text = resources.files("mentorguide.profile").joinpath("mentor1.toml").read_text("utf-8")
    f = tmp_path / "robot.toml"
    f.write_text(text, encoding="utf-8")
    by_path = load_profile(f)
    assert by_path.agents == load_profile("mentor1").agents
    assert by_path.source == str(f)


def _broken(mutate: Any) -> dict[str, Any]:
    data = copy.deepcopy(_raw())
    mutate(data)
    return data


def _agent(data: dict[str, Any], name: str) -> dict[str, Any]:
    return next(a for a in data["agent"] if a["name"] == name)


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (
            lambda d: _agent(d, "head").update(parent="neck"),
            r"agent 'head', key 'parent': unknown agent 'neck'",
        ),
        (lambda d: _agent(d, "android").update(parent="right_arm"), r"loops back"),
        (
            lambda d: d["agent"].append({"name": "head", "parent": "head_and_arms"}),
            r"agent 'head' is defined twice",
        ),
        (
            lambda d: d["tags"]["facial"].update(agent="face_agent"),
            r"tags.facial.agent': unknown agent 'face_agent'",
        ),
        (
            lambda d: _agent(d, "right_arm").update(default="pose:tail;neutral"),
            r"unknown agent 'tail'",
        ),
        (
            lambda d: _agent(d, "right_arm").update(background=["anim:right_arm;moonwalk;1"]),
            r"has no anim 'moonwalk'",
        ),
        (
            lambda d: _agent(d, "right_arm")["animations"].update(wave=-1.0),
            r"agent 'right_arm', key 'animations.wave'",
        ),
        (
            lambda d: _agent(d, "left_arm").update(resources=["right_arm"]),
            r"'right_arm' is already owned",
        ),
        (
            lambda d: _agent(d, "both_arms").update(resources=["hands"]),
            r"only leaf agents own resources",
        ),
        (lambda d: d.pop("agent"), r"no \[\[agent\]\] entries"),
        (
            lambda d: _agent(d, "carriage").update(safe_state="facial:neutral"),
            r"agent 'carriage', key 'safe_state': 'facial:neutral' acts on 'emotion'",
        ),
        (
            lambda d: _agent(d, "head").update(safe_state="pose:head;neutral"),
            r"agent 'head', key 'safe_state': give 'safe_pose' or 'safe_state', not both",
        ),
        (
            lambda d: _agent(d, "emotion").update(safe_state="facial:calm"),
            r"agent 'emotion', key 'safe_state': 'facial:calm': expected one of",
        ),
    ],
    ids=[
        "unknown-parent",
        "cycle",
        "duplicate",
        "tag-agent",
        "default-agent",
        "background-name",
        "negative-duration",
        "shared-resource",
        "resource-on-inner-node",
        "no-agents",
        "safe-state-of-another-agent",
        "safe-pose-and-safe-state",
        "safe-state-value",
    ],
)
def test_broken_profile_names_file_key_and_fix(mutate: Any, expected: str) -> None:
    with pytest.raises(ProfileError, match=expected) as info:
        profile_from_dict(_broken(mutate), source="broken.toml")
    assert "broken.toml" in str(info.value)


def test_missing_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(ProfileError, match=r"file not found.*bundled names: mentor1"):
        load_profile(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nname=", encoding="utf-8")
    with pytest.raises(ProfileError, match="not valid TOML"):
        load_profile(bad)
    assert issubclass(ProfileError, ValueError)


def test_mentor1_safe_states_are_the_spec_ones(profile: Profile) -> None:
    """SPEC §5: head and limbs neutral, emotion neutral, carriage facing the audience."""
    safe = {a.name: a.safe_action for a in profile.agents if a.safe_action is not None}
    assert safe == {
        "carriage": "turn:audience",
        "head": "pose:head;neutral",
        "right_arm": "pose:right_arm;neutral",
        "left_arm": "pose:left_arm;neutral",
        "emotion": "facial:neutral",
        "brows": "brows:neutral",
        "eyes": "eyes:neutral",
    }
