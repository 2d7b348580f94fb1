"""Generate or fall back: a dead endpoint still gives the robot a scenario, and says which."""

from __future__ import annotations

import socket
from pathlib import Path

from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.generation.fallback import fallback_scenario, generate_or_fallback
from mentorguide.generation.llm import OpenAIChatClient
from mentorguide.generation.store import ScenarioStore
from mentorguide.profile import Profile
from mentorguide.tour import Corpus, GenerationParams


def _dead_client() -> OpenAIChatClient:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return OpenAIChatClient(f"http://127.0.0.1:{port}/v1", "m", timeout=1.0, max_retries=3)


async def test_generated_and_saved(profile: Profile, corpus: Corpus, tmp_path: Path) -> None:
    store = ScenarioStore(tmp_path)
    exhibit = corpus.get("soft_gripper")
    outcome = await generate_or_fallback(exhibit, profile=profile, tour=corpus.tour, store=store)
    assert outcome.source == "generated" and outcome.saved is not None
    assert outcome.saved.read_text().strip() == outcome.text.strip()
    assert outcome.saved.metadata["generator"] == "offline"
    assert store.load("soft_gripper", exhibit.generation) is not None


async def test_dead_endpoint_plays_closest_stored(
    profile: Profile, corpus: Corpus, tmp_path: Path
) -> None:
    store = ScenarioStore(tmp_path)
    store.save(
        "soft_gripper",
        "<facial:joy> Stored, humorous.",
        GenerationParams(length=800, style="humorous"),
    )
    store.save(
        "soft_gripper",
        "<facial:sad> Stored, in Russian.",
        GenerationParams(length=800, language="ru"),
    )
    lines: list[str] = []
    async with _dead_client() as llm:
        outcome = await generate_or_fallback(
            corpus.get("soft_gripper"),
            GenerationParams(length=820, style="formal", language="en"),
            client=llm,
            profile=profile,
            tour=corpus.tour,
            store=store,
            progress=lines.append,
        )
    assert outcome.source == "stored"
    assert outcome.text.strip() == "<facial:joy> Stored, humorous."
    assert outcome.error is not None and "connection failed" in str(outcome.error)
    assert "same language" in outcome.reason and "style humorous" in outcome.reason
    assert str(outcome.stored.path if outcome.stored else "") in outcome.reason
    assert any(line.startswith("fallback:") for line in lines)


async def test_dead_endpoint_without_store_plays_base(
    profile: Profile, corpus: Corpus, tmp_path: Path
) -> None:
    exhibit = corpus.get("quadruped_robot")
    async with _dead_client() as llm:
        outcome = await generate_or_fallback(
            exhibit, client=llm, profile=profile, tour=corpus.tour, store=ScenarioStore(tmp_path)
        )
    assert outcome.source == "base"
    assert "hand-written base scenario" in outcome.reason and "scenario.txt" in outcome.reason
    assert "Pixel" in outcome.text
    assert (
        not outcome.scenario.has_errors
    )  # the base scenario's deliberate mistakes are repaired/dropped
    assert "<facial:excited>" not in outcome.text


async def test_no_base_generates_offline(profile: Profile) -> None:
    outcome = await fallback_scenario(
        "Pixel is a robot dog. It walks on four legs. Children love it.",
        GenerationParams(length=100),
        profile=profile,
    )
    assert outcome.source == "offline" and outcome.result is not None
    assert "generated one offline" in outcome.reason


async def test_llm_failures_mid_way_fall_back(
    profile: Profile, corpus: Corpus, tmp_path: Path
) -> None:
    with FakeChatServer([FakeReply.error(401, "bad key")]) as server:
        async with OpenAIChatClient(server.base_url, "m", max_retries=0) as llm:
            outcome = await generate_or_fallback(
                corpus.get("exoskeleton"),
                client=llm,
                profile=profile,
                tour=corpus.tour,
                store=ScenarioStore(tmp_path),
            )
    assert outcome.source == "base" and "401" in outcome.reason
    assert not list(tmp_path.rglob("*.txt"))  # a fallback is not saved as a new scenario


async def test_hanging_endpoint_falls_back_after_the_timeout(
    profile: Profile, corpus: Corpus, tmp_path: Path
) -> None:
    store = ScenarioStore(tmp_path)
    store.save(
        "soft_gripper", "<facial:joy> Stored.", GenerationParams(length=800, style="humorous")
    )
    with FakeChatServer([FakeReply.hanging(10.0)] * 2) as server:
        async with OpenAIChatClient(
            server.base_url, "m", timeout=0.2, max_retries=1, backoff=0.01
        ) as llm:
            outcome = await generate_or_fallback(
                corpus.get("soft_gripper"),
                client=llm,
                profile=profile,
                tour=corpus.tour,
                store=store,
            )
    assert outcome.source == "stored" and "no answer within 0.2 s" in outcome.reason
    assert len(server.requests) == 2
