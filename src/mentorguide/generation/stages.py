"""The two generation stages as one small interface, and its LLM implementation.

A :class:`Stages` object writes a narrative from a description (and rewrites it to a
measured length), and tags a narrative (and repairs its tags from a list of problems).
The pipeline (:mod:`mentorguide.generation.repair_loop`) owns the control flow; a stage
only turns one request into one text. :class:`LLMStages` builds each request from the
prompt files and the profile's catalog and sends it to a
:class:`~mentorguide.protocols.ChatClient`; :class:`mentorguide.generation.offline.OfflineStages`
does the same work without any LLM. The follow-ups are stateless: a length or repair
request carries the original request, the model's previous answer and the feedback, so a
stage keeps no conversation state between calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from mentorguide.generation.catalog import render_catalog, render_defaults
from mentorguide.generation.llm import public_url
from mentorguide.generation.prompts import PromptSet
from mentorguide.generation.text import length_bounds, normalise
from mentorguide.profile import Profile
from mentorguide.protocols import ChatClient, ChatMessage
from mentorguide.tour import GenerationParams, Tour

__all__ = ["LLMStages", "StageContext", "Stages"]


@dataclass(frozen=True)
class StageContext:
    """Everything a stage needs to know about one request."""

    description: str
    params: GenerationParams
    profile: Profile
    exhibit_id: str
    exhibit_title: str = ""
    tour: Tour | None = None
    location: str | None = None
    prompts: PromptSet | None = field(default=None, compare=False)

    @property
    def exhibit_ids(self) -> tuple[str, ...]:
        """Exhibit ids a tag may name: the tour's, or only this exhibit's without a tour."""
        if self.tour is not None:
            return self.tour.exhibit_ids
        return (self.exhibit_id,) if self.exhibit_id else ()

    def prompt_set(self) -> PromptSet:
        return self.prompts if self.prompts is not None else PromptSet.load(self.params.language)


@runtime_checkable
class Stages(Protocol):
    """Narrative and tagging, each with its follow-up. Called by the pipeline."""

    name: str
    """Shown in progress lines and stored as the scenario's ``model``."""

    async def narrate(self, ctx: StageContext) -> str:
        """Stage 1: a narrative of ``ctx.params.length`` characters from the description."""
        ...

    async def fit_length(self, ctx: StageContext, previous: str, measured: int) -> str:
        """Stage 1 follow-up: ``previous`` measured ``measured`` characters; fix the length."""
        ...

    async def tag(self, ctx: StageContext, narrative: str) -> str:
        """Stage 2: the narrative with action tags inserted (text unchanged)."""
        ...

    async def repair(
        self, ctx: StageContext, narrative: str, previous: str, problems: Sequence[str]
    ) -> str:
        """Stage 2 follow-up: ``previous`` had ``problems``; answer the whole tagged text again."""
        ...


class LLMStages:
    """Stages answered by a chat-completions LLM, prompts from the prompt files."""

    def __init__(self, client: ChatClient, *, temperature: float = 0.7) -> None:
        self.client = client
        self.temperature = temperature
        model = getattr(client, "model", None)
        self.name = f"llm:{model}" if model else "llm"
        self.requests = 0

    @property
    def model(self) -> str:
        return str(getattr(self.client, "model", "unknown"))

    @property
    def base_url(self) -> str | None:
        url = getattr(self.client, "public_base_url", None) or getattr(
            self.client, "base_url", None
        )
        return public_url(str(url)) if url else None

    async def _ask(self, messages: list[ChatMessage], temperature: float | None = None) -> str:
        self.requests += 1
        reply = await self.client.complete(
            messages, temperature=self.temperature if temperature is None else temperature
        )
        return _unfence(reply)

    # ------------------------------------------------------------------ narrative

    def _narrative_messages(self, ctx: StageContext) -> list[ChatMessage]:
        prompts = ctx.prompt_set()
        return prompts["narrative"].messages(_values(ctx, prompts))

    async def narrate(self, ctx: StageContext) -> str:
        return await self._ask(self._narrative_messages(ctx))

    async def fit_length(self, ctx: StageContext, previous: str, measured: int) -> str:
        prompts = ctx.prompt_set()
        values = _values(ctx, prompts)
        longer = measured < ctx.params.length
        values["measured"] = measured
        values["direction"] = prompts.words["direction.longer" if longer else "direction.shorter"]
        messages = [
            *self._narrative_messages(ctx),
            ChatMessage("assistant", previous),
            *prompts["length"].messages(values),
        ]
        return await self._ask(messages)

    # ------------------------------------------------------------------ tagging

    def _tagging_messages(
        self, ctx: StageContext, narrative: str, stage: str = "tagging"
    ) -> list[ChatMessage]:
        prompts = ctx.prompt_set()
        values = _values(ctx, prompts)
        values["narrative"] = narrative
        return prompts[stage].messages(values)

    async def tag(self, ctx: StageContext, narrative: str) -> str:
        return await self._ask(self._tagging_messages(ctx, narrative), temperature=0.3)

    async def repair(
        self,
        ctx: StageContext,
        narrative: str,
        previous: str,
        problems: Sequence[str],
        *,
        stage: str = "tagging",
    ) -> str:
        """``stage`` is the template the answer came from (``tagging`` or ``baseline``)."""
        prompts = ctx.prompt_set()
        values = _values(ctx, prompts)
        values["narrative"] = narrative
        values["problems"] = "\n".join(f"- {p}" for p in problems)
        messages = [
            *self._tagging_messages(ctx, narrative, stage),
            ChatMessage("assistant", previous),
            *prompts["repair"].messages(values),
        ]
        return await self._ask(messages, temperature=0.2)

    async def tag_baseline(self, ctx: StageContext, narrative: str) -> str:
        """The baseline annotation stage (the paper's baseline prompt, ``baseline.*.md``)."""
        return await self._ask(self._tagging_messages(ctx, narrative, "baseline"), temperature=0.3)

    async def repair_baseline(
        self, ctx: StageContext, narrative: str, previous: str, problems: Sequence[str]
    ) -> str:
        return await self.repair(ctx, narrative, previous, problems, stage="baseline")


def _values(ctx: StageContext, prompts: PromptSet) -> dict[str, object]:
    """The placeholder values every template of a request may use."""
    words = prompts.words
    low, high = length_bounds(ctx.params.length)
    exhibit_ids = ctx.exhibit_ids
    return {
        "robot_name": ctx.profile.name,
        "robot_description": ctx.profile.description,
        "location": ctx.location
        or (ctx.tour.name if ctx.tour is not None else None)
        or words["default_location"],
        "language_name": words["language_name"],
        "length": ctx.params.length,
        "min_length": low,
        "max_length": high,
        "style_text": words[f"style.{ctx.params.style}"],
        "audience_text": words[f"audience.{ctx.params.audience}"],
        "exhibit_title": ctx.exhibit_title or ctx.exhibit_id,
        "exhibit_id": ctx.exhibit_id,
        "exhibit_ids": ", ".join(exhibit_ids) if exhibit_ids else ctx.exhibit_id,
        "description": ctx.description.strip(),
        "narrative": "",
        "catalog": render_catalog(ctx.profile, words, exhibit_ids),
        "defaults": render_defaults(ctx.profile),
        "measured": 0,
        "direction": "",
        "problems": "",
    }


def _unfence(reply: str) -> str:
    """Strip a markdown code fence or surrounding quotes that models like to add."""
    text = reply.strip()
    if text.startswith("```") and text.endswith("```") and len(text) >= 6:
        inner = text[3:-3]
        first_newline = inner.find("\n")
        if first_newline >= 0 and " " not in inner[:first_newline].strip():
            inner = inner[first_newline + 1 :]
        text = inner.strip()
    if text.startswith('"""') and text.endswith('"""') and len(text) >= 6:
        text = text[3:-3].strip()
    return text if normalise(text) else reply
