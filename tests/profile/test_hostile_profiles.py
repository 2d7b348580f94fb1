"""Hostile profiles: non-finite or absurd numbers, deep agent chains, deep TOML (issue 10 §4)."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from mentorguide.backends.sim import SimRobot
from mentorguide.errors import ProfileError
from mentorguide.profile import load_profile, profile_from_dict
from mentorguide.profile.loader import MAX_AGENT_DEPTH


def _raw() -> dict[str, Any]:
    text = resources.files("mentorguide.profile").joinpath("mentor1.toml").read_text("utf-8")
    return tomllib.loads(text)


def _agent(data: dict[str, Any], name: str) -> dict[str, Any]:
    return next(a for a in data["agent"] if a["name"] == name)


@pytest.mark.parametrize(
    ("change", "key"),
    [
        (lambda d: d["tags"]["facial"].__setitem__("duration", float("inf")), "duration"),
        (lambda d: d["tags"]["facial"].__setitem__("duration", 1e308), "duration"),
        (lambda d: _agent(d, "head").__setitem__("default_delay", float("inf")), "default_delay"),
        (lambda d: _agent(d, "head").__setitem__("default_delay", float("nan")), "default_delay"),
        (lambda d: _agent(d, "right_arm")["animations"].__setitem__("wave", float("inf")), "wave"),
        (
            lambda d: _agent(d, "right_arm").__setitem__("background_delay", float("inf")),
            "background_delay",
        ),
        (lambda d: d.setdefault("control", {}).__setitem__("timeout_factor", 1e308), "timeout"),
    ],
    ids=["duration-inf", "duration-huge", "delay-inf", "delay-nan", "anim-inf", "bg-inf", "ctl"],
)
def test_non_finite_or_absurd_seconds_are_refused(change: Any, key: str) -> None:
    # was: duration = inf and default_delay = inf loaded, then an OverflowError in the run
    data = copy.deepcopy(_raw())
    change(data)
    with pytest.raises(ProfileError, match=key):
        profile_from_dict(data, source="bad.toml")


def _chain(depth: int) -> dict[str, Any]:
    data = copy.deepcopy(_raw())
    head = _agent(data, "head")
    chain = [
        {"name": f"link{i}", "parent": f"link{i - 1}" if i else "android"} for i in range(depth)
    ]
    head_copy = {**head, "name": "deep_head", "parent": chain[-1]["name"], "resources": ["deep"]}
    head_copy.pop("default", None)
    head_copy.pop("default_delay", None)
    head_copy.pop("safe_pose", None)
    data["agent"] = [*data["agent"], *chain, head_copy]
    return data


@pytest.mark.parametrize("depth", [990, 10_000])
def test_a_deep_agent_chain_is_refused_with_a_clear_error(depth: int) -> None:
    # was: 990 deep crashed with RecursionError in the simulator, 10 000 deep took 15 s to
    # load (a quadratic loop check and ancestor tables) and then crashed
    with pytest.raises(ProfileError, match=rf"levels deep; .* at most {MAX_AGENT_DEPTH} levels"):
        profile_from_dict(_chain(depth), source="deep.toml")


def test_a_chain_within_the_bound_loads_and_drives_the_simulator() -> None:
    profile = profile_from_dict(_chain(MAX_AGENT_DEPTH - 3), source="ok.toml")
    assert profile.ancestors["deep_head"][-1] == "android"
    assert "deep_head" in profile.descendants["android"]
    SimRobot(profile)  # walks the tree (it recursed in _limb_leaves)


def test_a_parent_loop_is_still_named() -> None:
    data = copy.deepcopy(_raw())
    _agent(data, "android")["parent"] = "head"
    with pytest.raises(ProfileError, match="loops back"):
        profile_from_dict(data, source="loop.toml")


@pytest.mark.parametrize("depth", [2_000, 200_000])
def test_deep_toml_arrays_are_a_clear_error(tmp_path: Path, depth: int) -> None:
    # was: RecursionError traceback from tomllib
    path = tmp_path / "deep.toml"
    path.write_text('[robot]\nname = "x"\nweird = ' + "[" * depth + "]" * depth + "\n")
    with pytest.raises(ProfileError, match=rf"profile {path}: .*nested too deeply"):
        load_profile(path)
