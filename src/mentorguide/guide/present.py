"""What the robot says at an exhibit (SPEC §10 "present"): stored or generated, else the
closest stored, else the hand-written ``scenario.txt``.

:class:`ScenarioChooser` wraps the generation pipeline for a tour: ``llm="none"`` (the
default) plays the closest stored scenario when a store is given, else ``scenario.txt``;
``offline`` generates with the deterministic offline generator; ``openai`` asks the LLM
client. Generation never blocks a tour longer than ``timeout`` seconds: past it, the
fallback is used (closest stored, else base, else offline), and the reason says so.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from typing import Literal

from mentorguide.errors import GenerationError
from mentorguide.generation.fallback import fallback_scenario, generate_or_fallback
from mentorguide.generation.offline import OfflineStages
from mentorguide.generation.store import ScenarioStore
from mentorguide.language import Scenario
from mentorguide.profile import Profile
from mentorguide.protocols import ChatClient
from mentorguide.tour import Corpus

__all__ = ["LLM_CHOICES", "ChosenScenario", "LLMChoice", "ScenarioChooser"]

LLMChoice = Literal["none", "offline", "openai"]
LLM_CHOICES: tuple[str, ...] = ("none", "offline", "openai")


@dataclass(frozen=True, slots=True)
class ChosenScenario:
    """The scenario an exhibit gets, where it came from (``generated``, ``stored``,
    ``base``, ``offline``) and why, in words."""

    scenario: Scenario
    source: str
    reason: str


class ScenarioChooser:
    """Chooses (and caches) each exhibit's scenario for one tour."""

    def __init__(
        self,
        corpus: Corpus,
        profile: Profile,
        *,
        llm: LLMChoice = "none",
        client: ChatClient | None = None,
        store: ScenarioStore | None = None,
        timeout: float = 20.0,
    ) -> None:
        if llm == "openai" and client is None:
            raise ValueError("ScenarioChooser: llm='openai' needs a client")
        self.corpus = corpus
        self.profile = profile
        self.llm = llm
        self.client = client
        self.store = store
        self.timeout = timeout
        self._cache: dict[str, ChosenScenario] = {}

    async def choose(self, exhibit_id: str) -> ChosenScenario:
        """The scenario for ``exhibit_id`` (the same one again when repeated)."""
        cached = self._cache.get(exhibit_id)
        if cached is not None:
            return cached
        entry = self.corpus.get(exhibit_id)
        tour = self.corpus.tour
        if self.llm == "none":
            outcome = await fallback_scenario(
                entry, profile=self.profile, tour=tour, store=self.store
            )
        else:
            try:
                async with asyncio.timeout(self.timeout):
                    outcome = await generate_or_fallback(
                        entry,
                        client=self.client,
                        stages=OfflineStages() if self.llm == "offline" else None,
                        profile=self.profile,
                        tour=tour,
                        store=self.store,
                    )
            except TimeoutError:
                outcome = await fallback_scenario(
                    entry,
                    profile=self.profile,
                    tour=tour,
                    store=self.store,
                    error=GenerationError(
                        f"exhibit '{exhibit_id}': generation took longer than "
                        f"{self.timeout:g} s (the tour's limit)"
                    ),
                )
        chosen = ChosenScenario(outcome.scenario, outcome.source, outcome.reason)
        self._cache[exhibit_id] = chosen
        return chosen

    async def prefetch(self, exhibit_ids: list[str]) -> None:
        """Choose every exhibit's scenario now (a virtual-time tour with a real LLM
        generates first, in real time)."""
        for exhibit_id in exhibit_ids:
            await self.choose(exhibit_id)
