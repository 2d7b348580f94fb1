"""Prompt files: shipped in both languages, checked placeholders, hashes, catalog from the profile."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from mentorguide.errors import GenerationError
from mentorguide.generation.catalog import render_catalog
from mentorguide.generation.llm import ScriptedChatClient
from mentorguide.generation.prompts import (
    LANGUAGES,
    OPTIONAL_STAGES,
    PROMPT_KEYS,
    STAGES,
    PromptSet,
    PromptTemplate,
    bundled_prompts_path,
)
from mentorguide.generation.stages import LLMStages, StageContext
from mentorguide.profile import Profile, profile_from_dict
from mentorguide.tour import Corpus, GenerationParams

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("language", LANGUAGES)
def test_bundled_sets_load(language: str) -> None:
    prompts = PromptSet.load(language)
    assert set(prompts.templates) == set(STAGES) | set(OPTIONAL_STAGES)
    assert prompts["narrative"].system and prompts["tagging"].system
    assert "{catalog}" in prompts["tagging"].system
    assert prompts["tagging"].keys <= PROMPT_KEYS
    assert {"catalog", "defaults"} <= prompts["baseline"].keys <= PROMPT_KEYS
    assert len(prompts.hashes) == len(STAGES) + len(OPTIONAL_STAGES) + 1
    assert all(len(h) == 64 for h in prompts.hashes.values())


def test_prompts_ship_inside_the_package() -> None:
    folder = bundled_prompts_path()
    assert folder.parent.name == "mentorguide"
    assert (folder / "tagging.en.md").is_file() and (folder / "narrative.ru.md").is_file()
    # the repository's prompts/ folder points at the package copy, it does not duplicate it
    root = REPO / "prompts"
    assert not list(root.glob("*.md")) or [p.name for p in root.glob("*.md")] == ["README.md"]


def test_unknown_placeholder_is_reported_with_its_file(tmp_path: Path) -> None:
    with pytest.raises(GenerationError, match=r"unknown placeholder\(s\) \['lenght'\]"):
        PromptTemplate.parse("=== user ===\nWrite {lenght} chars", name="x", source="x.en.md")


def test_bad_sections(tmp_path: Path) -> None:
    with pytest.raises(GenerationError, match="no '=== user ==='"):
        PromptTemplate.parse("=== system ===\nhi", name="x", source="x")
    with pytest.raises(GenerationError, match="unknown section"):
        PromptTemplate.parse("=== assistant ===\nhi", name="x", source="x")
    with pytest.raises(GenerationError, match="before the first section"):
        PromptTemplate.parse("hello\n=== user ===\nhi", name="x", source="x")


def test_edited_prompt_folder_changes_hash_and_text(tmp_path: Path) -> None:
    folder = tmp_path / "prompts"
    shutil.copytree(bundled_prompts_path(), folder)
    original = PromptSet.load("en")
    path = folder / "narrative.en.md"
    path.write_text(path.read_text(encoding="utf-8") + "\nSpeak like a pirate.\n", encoding="utf-8")
    edited = PromptSet.load("en", folder)
    assert edited.hashes["narrative.en.md"] != original.hashes["narrative.en.md"]
    assert edited.hashes["tagging.en.md"] == original.hashes["tagging.en.md"]
    assert "pirate" in edited["narrative"].user


def test_missing_language_names_the_fix() -> None:
    with pytest.raises(GenerationError, match=r"no narrative\.de\.md.*\['en', 'ru'\]"):
        PromptSet.load("de")


def test_missing_words_key(tmp_path: Path) -> None:
    folder = tmp_path / "p"
    shutil.copytree(bundled_prompts_path(), folder)
    words = folder / "words.en.txt"
    words.write_text(
        "\n".join(
            line
            for line in words.read_text(encoding="utf-8").splitlines()
            if not line.startswith("style.formal")
        ),
        encoding="utf-8",
    )
    with pytest.raises(GenerationError, match=r"style\.formal"):
        PromptSet.load("en", folder)


def test_catalog_lists_every_action_of_the_profile(profile: Profile) -> None:
    text = render_catalog(profile, PromptSet.load("en").words, ["mentor1_robot", "exoskeleton"])
    for agent in profile.agents:
        for pose in agent.poses:
            assert pose in text, pose
        for name in agent.animations:
            assert name in text, name
    for tag, spec in profile.tags.items():
        assert f"<{tag}:" in text
        assert f"priority {spec.priority}" in text
        for value in spec.values:
            assert value in text
    assert "count_on_fingers 3" in text  # durations from the catalog
    assert "<exh:mentor1_robot>" in text
    assert "instant" in text and "long" in text


def test_catalog_follows_a_new_robot() -> None:
    robot = profile_from_dict(
        {
            "robot": {"name": "Pepperoni"},
            "tags": {
                "anim": {"priority": 3},
                "pose": {"priority": 2, "duration": 1.0},
                "facial": {
                    "priority": 2,
                    "agent": "face",
                    "duration": 0.2,
                    "values": ["calm", "glee"],
                },
            },
            "agent": [
                {"name": "torso"},
                {
                    "name": "tail",
                    "parent": "torso",
                    "resources": ["tail"],
                    "description": "A fluffy tail.",
                    "poses": ["down", "up"],
                    "animations": {"wag": 0.7, "spin": 2.0},
                },
                {"name": "face", "resources": ["screen"]},
            ],
        }
    )
    text = render_catalog(robot, PromptSet.load("ru").words)
    assert "tail" in text and "A fluffy tail" in text and "wag 0.7" in text and "spin 2" in text
    assert "glee" in text and "right_arm" not in text and "wave" not in text
    assert "<anim:tail;wag;1> (мгновенное" in text and "<pose:tail;down> (долгое" in text


async def test_tagging_request_is_built_from_the_catalog(profile: Profile, corpus: Corpus) -> None:
    client = ScriptedChatClient(["x"])
    ctx = StageContext(
        description="d",
        params=GenerationParams(length=500),
        profile=profile,
        exhibit_id="soft_gripper",
        tour=corpus.tour,
    )
    await LLMStages(client).tag(ctx, "A narrative.")
    system = client.requests[0][0].content
    assert render_catalog(profile, PromptSet.load("en").words, corpus.tour.exhibit_ids) in system
    assert "The current exhibit is soft_gripper" in system
    assert "A narrative." in client.requests[0][1].content
