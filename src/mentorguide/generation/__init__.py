"""Scenario generation: two-stage LLM pipeline, offline generator, scenario store.

The public names: :func:`generate_scenario` (the pipeline), :func:`generate_or_fallback`
(pipeline + store + fallback), :class:`OpenAIChatClient` (any OpenAI-compatible endpoint),
:class:`OfflineStages` (no LLM), :class:`ScenarioStore`, :class:`PromptSet` and
:func:`render_catalog` (the tagging prompt's action list, from the robot profile).
"""

from mentorguide.generation.catalog import render_catalog
from mentorguide.generation.fallback import (
    GenerationOutcome,
    fallback_scenario,
    generate_or_fallback,
)
from mentorguide.generation.llm import OpenAIChatClient, ScriptedChatClient, public_url
from mentorguide.generation.offline import OfflineStages, extract_narrative, tag_narrative
from mentorguide.generation.prompts import PromptSet, bundled_prompts_path
from mentorguide.generation.repair_loop import GenerationResult, generate_scenario
from mentorguide.generation.stages import LLMStages, StageContext, Stages
from mentorguide.generation.store import ScenarioStore, StoredScenario, parameter_distance
from mentorguide.generation.text import length_bounds, measure, tolerance

__all__ = [
    "GenerationOutcome",
    "GenerationResult",
    "LLMStages",
    "OfflineStages",
    "OpenAIChatClient",
    "PromptSet",
    "ScenarioStore",
    "ScriptedChatClient",
    "StageContext",
    "Stages",
    "StoredScenario",
    "bundled_prompts_path",
    "extract_narrative",
    "fallback_scenario",
    "generate_or_fallback",
    "generate_scenario",
    "length_bounds",
    "measure",
    "parameter_distance",
    "public_url",
    "render_catalog",
    "tag_narrative",
    "tolerance",
]
