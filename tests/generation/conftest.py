"""Shared by the generation tests: the quadruped exhibit's parameters and narrative, a key
in the environment, and a client of the fake chat server with fast retries."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from mentorguide.generation.fake_server import FakeChatServer
from mentorguide.generation.llm import OpenAIChatClient
from mentorguide.tour import GenerationParams

PARAMS = GenerationParams(length=300, style="humorous", audience="schoolchildren", language="en")
NARRATIVE = (
    "Good afternoon and welcome! In front of you is Pixel, our small four-legged robot. "
    "It walks, trots and even jumps, and it keeps its balance on rough ground. Engineers use "
    "it to study how legs absorb impacts. Would you like to see it walk? Then please step a "
    "little closer and watch its feet."
)
"""What the narrative stage answers for ``quadruped_robot`` in these tests."""

STAGE_KEY = "sk-stage-SECRET-42"


@pytest.fixture
def key_env(monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """The name of an environment variable holding :data:`STAGE_KEY`."""
    monkeypatch.setenv("MG_STAGE_KEY", STAGE_KEY)
    yield "MG_STAGE_KEY"


def stage_client(server: FakeChatServer, env: str) -> OpenAIChatClient:
    """A client of ``server`` with its key in ``env``: 2 s timeout, one fast retry."""
    return OpenAIChatClient(
        server.base_url, "fake-gpt", api_key_env=env, timeout=2.0, max_retries=1, backoff=0.01
    )
