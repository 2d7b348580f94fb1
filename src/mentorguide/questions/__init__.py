"""Questions from listeners (SPEC §11): answers made offline or by an LLM, and the flow that
pauses the narrative, thinks, answers and resumes (:mod:`mentorguide.questions.flow`)."""

from __future__ import annotations

from mentorguide.questions.answer import (
    DEFAULT_TIMEOUT,
    Answer,
    AnswerContext,
    answer_question,
    llm_answer,
    offline_answer,
    rank_sentences,
)

__all__ = [
    "DEFAULT_TIMEOUT",
    "Answer",
    "AnswerContext",
    "answer_question",
    "llm_answer",
    "offline_answer",
    "rank_sentences",
]
