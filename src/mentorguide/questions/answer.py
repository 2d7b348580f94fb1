"""Answering a listener's question (SPEC §11): a short tagged scenario, by an LLM or offline.

With an LLM (any :class:`~mentorguide.protocols.ChatClient`), the prompt
``prompts/answer.<language>.md`` gets the exhibit's description, what the robot has said
so far and the question; the reply is validated like any scenario (parsed against the
profile and the tour: only catalog actions within bounds survive, everything else is
dropped; one repair round goes back to the LLM while time is left) and cut to at most
:data:`MAX_ANSWER_CHARS` spoken characters at a sentence end. The LLM is never waited on
longer than ``timeout``: then, or on any LLM error, the offline answer is used.

The **offline answer** is the description's sentence that best matches the question, by
a small BM25 ranking (:func:`rank_sentences`): words are lower-cased (NFKC), split on
non-letters, stop words of the language dropped (``prompts/answer_words.<language>.txt``)
and each word cut to its first :data:`PREFIX` letters, a crude language-independent
normalisation (``robots``, ``robotic`` → ``robot``; ``гриппера`` → ``грипп``; no stemmer); a sentence scores the
BM25 sum over the question's words (k1 = 1.2, b = 0.75, idf over the description's
sentences). A sentence that shares no word with the question scores 0; with no sentence
above 0 the robot defers politely in the tour's language (the words file's
``deferral``). The sentence is tagged by the offline tagging rules, after the words
file's ``lead_in`` (an interested face), without the tags that would take the gaze away
from the listener who asked (``exh``, ``look``, ``turn``).
"""

from __future__ import annotations

import asyncio
import math
import re
import time
import unicodedata
from collections import Counter
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Literal

from mentorguide.errors import GenerationError
from mentorguide.generation.catalog import render_catalog
from mentorguide.generation.offline import tag_narrative
from mentorguide.generation.prompts import (
    LANGUAGES,
    PromptSet,
    PromptTemplate,
    bundled_prompts_path,
    parse_words,
)
from mentorguide.generation.text import normalise, sanitise_narrative, split_sentences
from mentorguide.language import Exh, Look, Scenario, Turn, parse
from mentorguide.profile import Profile
from mentorguide.protocols import ChatClient, ChatMessage
from mentorguide.tour import Exhibit, Tour

__all__ = [
    "DEFAULT_TIMEOUT",
    "MAX_ANSWER_CHARS",
    "PREFIX",
    "Answer",
    "AnswerContext",
    "answer_question",
    "llm_answer",
    "offline_answer",
    "rank_sentences",
]

DEFAULT_TIMEOUT = 4.0
"""Seconds the robot waits for an LLM answer before it answers offline."""

MAX_ANSWER_CHARS = 400
"""An answer is cut at a sentence end to at most this many spoken characters."""

PREFIX = 5
"""Words are compared by their first this many letters (see the module docstring)."""

_K1, _B = 1.2, 0.75
_WORD = re.compile(r"\w+")

AnswerSource = Literal["llm", "offline"]


@dataclass(frozen=True)
class AnswerContext:
    """What an answer is made from: the exhibit, what was said so far, the robot."""

    description: str
    profile: Profile
    tour: Tour | None = None
    exhibit_id: str = "exhibit"
    exhibit_title: str = ""
    narrative: str = ""
    language: str = "en"
    location: str | None = None


@dataclass(frozen=True)
class Answer:
    """An answer ready to speak: the validated scenario and where it came from."""

    scenario: Scenario
    source: AnswerSource
    note: str = ""
    """Why this source (e.g. ``llm timed out after 4 s``), empty when nothing went wrong."""
    seconds: float = 0.0
    """Wall time spent making it."""

    @property
    def text(self) -> str:
        """The spoken text (tags removed)."""
        return self.scenario.text

    @property
    def spoken(self) -> str:
        """The spoken text with white space normalised (what the trace records)."""
        return normalise(self.scenario.text)

    @property
    def tagged(self) -> str:
        """The canonical scenario text, tags included."""
        return self.scenario.render()


# --------------------------------------------------------------------------- words


@dataclass(frozen=True)
class _Words:
    stopwords: frozenset[str]
    lead_in: str
    deferral: str


@cache
def _words(language: str, folder: str | None = None) -> _Words:
    root = Path(folder) if folder is not None else bundled_prompts_path()
    path = root / f"answer_words.{language}.txt"
    if not path.is_file():
        if language != "en" and folder is None:
            return _words("en")  # no words for this language: English, rather than nothing
        raise GenerationError(
            f"prompts folder {root}: no {path.name}; copy answer_words.en.txt and translate it"
        )
    words = parse_words(
        path.read_text(encoding="utf-8"),
        str(path),
        required=frozenset({"stopwords", "lead_in", "deferral"}),
    )
    return _Words(
        frozenset(_fold(w) for w in words["stopwords"].split()),
        words["lead_in"],
        words["deferral"],
    )


def _fold(word: str) -> str:
    return unicodedata.normalize("NFKC", word).casefold().replace("ё", "е")


def _terms(text: str, stopwords: frozenset[str]) -> list[str]:
    out = []
    for raw in _WORD.findall(unicodedata.normalize("NFKC", text)):
        word = _fold(raw)
        if word in stopwords or (word.isdigit() and len(word) < 2):
            continue
        out.append(word[:PREFIX])
    return out


# --------------------------------------------------------------------------- offline


def rank_sentences(
    question: str, description: str, *, language: str = "en"
) -> list[tuple[float, str]]:
    """The description's sentences with their BM25 score for ``question``, best first
    (ties: the earlier sentence); see the module docstring for the normalisation."""
    stop = _words(language).stopwords
    sentences = split_sentences(sanitise_narrative(description))
    docs = [_terms(s, stop) for s in sentences]
    query = set(_terms(question, stop))
    if not docs or not query:
        return [(0.0, s) for s in sentences]
    n = len(docs)
    avg = sum(len(d) for d in docs) / n or 1.0
    df = Counter(term for d in docs for term in set(d))
    scored: list[tuple[float, int, str]] = []
    for i, (sentence, doc) in enumerate(zip(sentences, docs, strict=True)):
        tf = Counter(doc)
        score = 0.0
        for term in query:
            f = tf.get(term, 0)
            if not f:
                continue
            idf = math.log(1.0 + (n - df[term] + 0.5) / (df[term] + 0.5))
            score += idf * f * (_K1 + 1) / (f + _K1 * (1 - _B + _B * len(doc) / avg))
        scored.append((score, i, sentence))
    scored.sort(key=lambda x: (-x[0], x[1]))
    return [(round(score, 6), sentence) for score, _, sentence in scored]


def offline_answer(question: str, ctx: AnswerContext) -> Answer:
    """The description's best-matching sentence (tagged offline), else a polite deferral."""
    started = time.perf_counter()
    words = _words(ctx.language)
    ranked = rank_sentences(question, ctx.description, language=ctx.language)
    tour = _lint_tour(ctx)
    if ranked and ranked[0][0] > 0:
        sentence = _cut(ranked[0][1])
        tagged = tag_narrative(
            sentence,
            profile=ctx.profile,
            exhibit_id=ctx.exhibit_id,
            exhibit_ids=tour.exhibit_ids,
            language=ctx.language if ctx.language in LANGUAGES else "en",
        )
        text, note = f"{words.lead_in} {_without_gaze(tagged, ctx, tour)}", ""
    else:
        text, note = words.deferral, "no sentence of the description matches the question"
    scenario = parse(parse(text, ctx.profile, tour).render(), ctx.profile, tour)
    return Answer(scenario, "offline", note, time.perf_counter() - started)


def _without_gaze(tagged: str, ctx: AnswerContext, tour: Tour) -> str:
    """The offline tags minus those that take the head away from the listener who asked
    (``exh``, ``look``, ``turn``): an answer is given looking at that person."""
    scenario = parse(tagged, ctx.profile, tour)
    out, prev = [], 0
    for tag in scenario.tags:
        out.append(scenario.text[prev : tag.offset])
        if not isinstance(tag.action, Exh | Look | Turn):
            out.append(tag.action.render())
        prev = tag.offset
    out.append(scenario.text[prev:])
    return "".join(out)


def _cut(text: str, limit: int = MAX_ANSWER_CHARS) -> str:
    """At most ``limit`` characters, cut after a sentence (or a word) when longer."""
    text = normalise(text)
    if len(text) <= limit:
        return text
    kept = ""
    for sentence in split_sentences(text):
        if len(kept) + len(sentence) + 1 > limit:
            break
        kept = f"{kept} {sentence}".strip()
    if kept:
        return kept
    return text[:limit].rsplit(" ", 1)[0].rstrip(",;:") + "…"


# --------------------------------------------------------------------------- llm


def _lint_tour(ctx: AnswerContext) -> Tour:
    if ctx.tour is not None and ctx.tour.exhibit(ctx.exhibit_id) is not None:
        return ctx.tour
    if ctx.tour is not None:
        return ctx.tour
    return Tour(exhibits=(Exhibit(id=ctx.exhibit_id, position=(1.5, 0.0, 1.0)),))


@cache
def _template(language: str, folder: str | None = None) -> PromptTemplate:
    root = Path(folder) if folder is not None else bundled_prompts_path()
    path = root / f"answer.{language}.md"
    if not path.is_file():
        raise GenerationError(
            f"prompts folder {root}: no {path.name}; add it (copy answer.en.md and translate it)"
        )
    return PromptTemplate.parse(path.read_text(encoding="utf-8"), name="answer", source=str(path))


def _messages(question: str, ctx: AnswerContext) -> list[ChatMessage]:
    language = ctx.language if ctx.language in LANGUAGES else "en"
    prompts = PromptSet.load(language)
    tour = _lint_tour(ctx)
    ids = tour.exhibit_ids or (ctx.exhibit_id,)
    values: dict[str, object] = {
        "robot_name": ctx.profile.name,
        "location": ctx.location
        or (ctx.tour.name if ctx.tour is not None else None)
        or prompts.words["default_location"],
        "language_name": prompts.words["language_name"],
        "exhibit_title": ctx.exhibit_title or ctx.exhibit_id,
        "exhibit_id": ctx.exhibit_id,
        "exhibit_ids": ", ".join(ids),
        "catalog": render_catalog(ctx.profile, prompts.words, ids),
        "description": ctx.description.strip(),
        "narrative": ctx.narrative.strip(),
        # the listener's words are data: no tag-like text, no quote fence to break out of
        "question": sanitise_narrative(question).replace('"""', '"'),
    }
    return _template(language).messages(values)


async def llm_answer(question: str, ctx: AnswerContext, client: ChatClient) -> Answer:
    """Ask the LLM (no deadline here: :func:`answer_question` puts one around it)."""
    started = time.perf_counter()
    messages = _messages(question, ctx)
    reply = await client.complete(messages, temperature=0.4)
    tour = _lint_tour(ctx)
    scenario = _validated(reply, ctx, tour)
    note = ""
    if scenario.has_errors:
        problems = "\n".join(f"- line {d.line}, col {d.col}: {d.message}" for d in scenario.errors)
        repair = [
            *messages,
            ChatMessage("assistant", reply),
            ChatMessage(
                "user",
                f"Your answer has problems:\n{problems}\nReply with the corrected answer only, "
                "using only the listed actions.",
            ),
        ]
        try:
            fixed = _validated(await client.complete(repair, temperature=0.2), ctx, tour)
        except GenerationError as exc:
            fixed, note = scenario, f"repair round failed ({exc}); bad tags dropped"
        if not fixed.text.strip():
            fixed = scenario
        if fixed.has_errors:
            note = note or f"{len(fixed.errors)} bad tag(s) dropped after a repair round"
        scenario = fixed
    final = _truncate(scenario, ctx, tour)
    if not final.text.strip():
        raise GenerationError("the LLM answered no speech")
    return Answer(final, "llm", note, time.perf_counter() - started)


def _validated(reply: str, ctx: AnswerContext, tour: Tour) -> Scenario:
    """Parse a reply as a scenario (a code fence around it is forgiven)."""
    text = reply.strip()
    if text.startswith("```") and text.endswith("```") and len(text) >= 6:
        text = text[3:-3].split("\n", 1)[-1] if "\n" in text[3:-3] else text[3:-3]
    return parse(text, ctx.profile, tour)


def _truncate(scenario: Scenario, ctx: AnswerContext, tour: Tour) -> Scenario:
    """The canonical scenario, cut to at most :data:`MAX_ANSWER_CHARS` of speech."""
    if len(scenario.text) <= MAX_ANSWER_CHARS:
        return parse(scenario.render(), ctx.profile, tour)
    cut_at = _cut_offset(scenario.text)
    out, prev = [], 0
    for tag in scenario.tags:
        if tag.offset >= cut_at:
            break
        out.append(scenario.text[prev : tag.offset])
        out.append(tag.action.render())
        prev = tag.offset
    out.append(scenario.text[prev:cut_at])
    return parse("".join(out), ctx.profile, tour)


def _cut_offset(text: str) -> int:
    """Where to cut ``text`` so that at most :data:`MAX_ANSWER_CHARS` remain."""
    limit = MAX_ANSWER_CHARS
    best = 0
    for match in re.finditer(r"[.!?…](\s|$)", text):
        if match.start() + 1 > limit:
            break
        best = match.start() + 1
    if best:
        return best
    space = text.rfind(" ", 0, limit)
    return space if space > 0 else limit


async def answer_question(
    question: str,
    ctx: AnswerContext,
    *,
    client: ChatClient | None = None,
    timeout: float = DEFAULT_TIMEOUT,
) -> Answer:
    """An answer from the LLM within ``timeout`` seconds, else (or without a client, or on
    any LLM error) the offline answer; never raises for the LLM's sake."""
    if client is None:
        return offline_answer(question, ctx)
    started = time.perf_counter()
    try:
        async with asyncio.timeout(timeout):
            return await llm_answer(question, ctx, client)
    except TimeoutError:
        note = f"the LLM did not answer within {timeout:g} s"
    except GenerationError as exc:
        note = f"the LLM failed ({exc})"
    offline = offline_answer(question, ctx)
    return Answer(
        offline.scenario, "offline", f"{note}; answered offline", time.perf_counter() - started
    )
