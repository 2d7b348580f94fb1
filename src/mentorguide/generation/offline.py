"""The offline generator: both stages with no LLM at all (the embedded default, SPEC §8).

Narrative: an *extract* of the description. Sentences are scored (frequent content words,
position in the text and in its paragraph, overlap with the title, and small nudges for
style and audience), and the best-scoring set whose joined length falls within the
tolerance is chosen by an exact 0/1 knapsack over lengths, then said in the original
order between an opening and a closing line (``offline.<language>.txt``).

Tagging: rules over cue words, with every action taken from the robot profile's catalog
(an action the robot lacks is skipped): greetings → a wave, the exhibit named or shown
("this", "here", "in front of you", «это», «перед вами») → ``<exh:ID>``, questions →
``<facial:question>``, enumerations → counting on fingers, sentiment words → emotions,
and a rotating set of other gestures for variety. Instant actions go right before their
word; long ones at the start of their sentence. Everything is deterministic: the same
input gives the same scenario.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mentorguide.generation.catalog import INSTANT_SECONDS, action_duration
from mentorguide.generation.prompts import bundled_prompts_path, parse_words
from mentorguide.generation.stages import StageContext
from mentorguide.generation.text import (
    length_bounds,
    normalise,
    sanitise_narrative,
    split_sentences,
)
from mentorguide.profile import Profile

__all__ = ["OFFLINE_KEYS", "OfflineStages", "OfflineWords", "extract_narrative", "tag_narrative"]

OFFLINE_KEYS: frozenset[str] = frozenset(
    {
        "opening.formal",
        "opening.humorous",
        "closing.formal",
        "closing.humorous",
        "this_exhibit",
        "greeting",
        "deixis",
        "enumeration",
        "conjunction",
        "joy",
        "surprise",
        "sad",
        "fear",
        "interest",
        "sly",
        "stopwords",
    }
)
"""Keys of ``offline.<language>.txt``."""

_SENTIMENTS = ("surprise", "joy", "sad", "fear", "interest", "sly")


@dataclass(frozen=True)
class OfflineWords:
    """The offline generator's words for one language."""

    language: str
    lines: dict[str, str]
    cues: dict[str, tuple[str, ...]]
    source: str = ""
    sha256: str = ""

    @classmethod
    def load(cls, language: str, folder: str | Path | None = None) -> OfflineWords:
        root = Path(folder) if folder is not None else bundled_prompts_path()
        path = root / f"offline.{language}.txt"
        if not path.is_file():
            path = root / "offline.en.txt"
        text = path.read_text(encoding="utf-8")
        words = parse_words(text, str(path), OFFLINE_KEYS)
        cues = {
            k: tuple(c.strip().lower() for c in v.split(",") if c.strip())
            for k, v in words.items()
            if not k.startswith(("opening.", "closing.", "this_"))
        }
        return cls(
            language=language,
            lines=words,
            cues=cues,
            source=path.name,
            sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(),
        )


# --------------------------------------------------------------------------- narrative


@dataclass(frozen=True)
class _Sentence:
    text: str
    paragraph: int
    first_in_paragraph: bool


def _sentences(description: str) -> list[_Sentence]:
    out: list[_Sentence] = []
    for p_index, paragraph in enumerate(re.split(r"\n\s*\n", description)):
        clean = sanitise_narrative(paragraph)
        for s_index, sentence in enumerate(split_sentences(clean)):
            out.append(_Sentence(sentence, p_index, s_index == 0))
    return out


def _words(text: str) -> list[str]:
    return re.findall(r"\w+", text.lower())


def _score(
    sentences: Sequence[_Sentence], title: str, style: str, audience: str, w: OfflineWords
) -> list[float]:
    stop = frozenset(w.cues["stopwords"])
    humour = w.cues["sly"]
    content = [[x for x in _words(s.text) if len(x) >= 4 and x not in stop] for s in sentences]
    freq = Counter(w for words in content for w in set(words))
    title_words = {w for w in _words(title) if len(w) >= 4}
    mean_len = sum(len(s.text) for s in sentences) / max(1, len(sentences))
    scores: list[float] = []
    for index, (sentence, words) in enumerate(zip(sentences, content, strict=True)):
        unique = set(words)
        base = sum(math.log1p(freq[w]) for w in unique) / math.sqrt(len(unique) + 1)
        score = base * math.sqrt(len(sentence.text) / mean_len)
        if index == 0:
            score += 1.5
        if sentence.first_in_paragraph:
            score += 0.4
        score -= 0.08 * sentence.paragraph
        if unique & title_words:
            score += 0.5
        numbers = len(re.findall(r"\d+", sentence.text))
        if audience == "schoolchildren":
            score -= 0.25 * numbers
        elif audience == "adults":
            score -= 0.1 * numbers
        else:
            score += 0.15 * min(numbers, 3)
        funny = _find_cue(sentence.text, humour) is not None or "!" in sentence.text
        if funny:
            score += 0.8 if style == "humorous" else -0.3
        scores.append(max(score, 0.01))
    return scores


def _knapsack(
    costs: Sequence[int], scores: Sequence[float], low: int, high: int, target: int
) -> list[int]:
    """Indices whose costs sum into [low, high] with the most score (closest sum if none).

    Sums within half the tolerance of ``target`` are preferred when there are any, so an
    extract lands near the target rather than at the edge of the window.
    """
    if high <= 0:
        return []
    neg = -1.0
    best = [neg] * (high + 1)
    best[0] = 0.0
    took: list[bytearray] = []
    for cost, score in zip(costs, scores, strict=True):
        row = bytearray(high + 1)
        if cost <= high:
            for total in range(high, cost - 1, -1):
                prev = best[total - cost]
                if prev >= 0.0 and prev + score > best[total]:
                    best[total] = prev + score
                    row[total] = 1
        took.append(row)
    reachable = [t for t in range(high + 1) if best[t] >= 0.0]
    in_window = [t for t in reachable if t >= low]
    if in_window:
        half = max(1, (high - low) // 4)
        near = [t for t in in_window if abs(t - target) <= half] or in_window
        total = max(near, key=lambda t: (best[t], -abs(t - target)))
    else:
        total = max(reachable)  # the description is too short: take the longest extract
    chosen: list[int] = []
    for index in range(len(costs) - 1, -1, -1):
        if took[index][total]:
            chosen.append(index)
            total -= costs[index]
    return sorted(chosen)


def _trim(text: str, limit: int) -> str:
    """Cut ``text`` to at most ``limit`` characters at a word boundary, ending a sentence."""
    if len(text) <= limit:
        return text
    cut = text[: max(0, limit - 1)]
    space = cut.rfind(" ")
    if space > 0:
        cut = cut[:space]
    return cut.rstrip(" ,;:—-") + "."


def extract_narrative(
    description: str,
    *,
    length: int,
    style: str = "formal",
    audience: str = "adults",
    title: str = "",
    words: OfflineWords | None = None,
    language: str = "en",
) -> str:
    """An extractive narrative of ``length`` characters (±tolerance) from a description."""
    w = words if words is not None else OfflineWords.load(language)
    low, high = length_bounds(length)
    sentences = _sentences(description)
    subject = title.strip() or w.lines["this_exhibit"]
    opening = w.lines[f"opening.{style}"].replace("{title}", subject)
    closing = w.lines[f"closing.{style}"].replace("{title}", subject)
    frame: list[str] = [opening, closing]
    if length < 4 * (len(opening) + len(closing)):
        frame = [opening] if length >= 4 * len(opening) else []
    fixed = sum(len(f) + 1 for f in frame)
    scores = _score(sentences, title, style, audience, w)
    costs = [len(s.text) + 1 for s in sentences]
    chosen = _knapsack(
        costs,
        scores,
        max(0, low - fixed + 1),
        max(0, high - fixed + 1),
        max(0, length - fixed + 1),
    )
    body = [sentences[i].text for i in chosen]
    if not body and sentences:  # even the shortest sentence is too long: cut the best one
        best = max(range(len(sentences)), key=lambda i: (scores[i], -i))
        body = [_trim(sentences[best].text, max(1, high - fixed))]
    parts = [frame[0], *body, *frame[1:]] if frame else body
    text = normalise(" ".join(parts))
    if len(text) > high:
        text = _trim(text, high)
    return text


# --------------------------------------------------------------------------- tagging


def _find_cue(sentence: str, cues: Sequence[str]) -> int | None:
    """Character index of the earliest cue in ``sentence`` (whole word, ``*`` = prefix)."""
    lower = sentence.lower()
    best: int | None = None
    for cue in cues:
        stem = cue.rstrip("*")
        if not stem:
            continue
        tail = r"" if cue.endswith("*") else r"(?!\w)"
        match = re.search(r"(?<!\w)" + re.escape(stem) + tail, lower)
        if match is not None and (best is None or match.start() < best):
            best = match.start()
    return best


class _Catalog:
    """What this robot can do, looked up by the rules (missing actions are skipped)."""

    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        agents = list(profile.pose_agents)
        arms = [a for a in agents if "right" in a] + [a for a in agents if "left" in a]
        self.arm_order = arms + [a for a in agents if a not in arms]
        facial = profile.tags.get("facial")
        self.emotions = set(facial.values) if facial is not None else set()
        brows = profile.tags.get("brows")
        self.brows = set(brows.values) if brows is not None else set()

    def anim(self, name: str, *, avoid: str | None = None) -> str | None:
        owners = [a for a in self.arm_order if name in self.profile.agent_map[a].animations]
        if not owners:
            return None
        pick = next((a for a in owners if a != avoid), owners[0])
        return f"<anim:{pick};{name};1>"

    def pose(self, agent_hint: str, name: str) -> str | None:
        owners = [a for a in self.arm_order if name in self.profile.agent_map[a].poses]
        for a in owners:
            if agent_hint in a:
                return f"<pose:{a};{name}>"
        return f"<pose:{owners[0]};{name}>" if owners else None

    def facial(self, emotion: str) -> str | None:
        return f"<facial:{emotion}>" if emotion in self.emotions else None

    def is_long(self, tag: str) -> bool:
        type_, _, rest = tag[1:-1].partition(":")
        params = rest.split(";")
        if type_ == "anim":
            return action_duration(self.profile, "anim", params[0], params[1]) >= INSTANT_SECONDS
        return type_ in ("exh", "turn", "pose") or (
            action_duration(self.profile, type_) >= INSTANT_SECONDS
        )

    def variety(self) -> list[str]:
        """Other gestures for sentences no rule fired on, in a fixed rotation."""
        candidates = [
            self.anim("show_space"),
            "<look:listener>" if "look" in self.profile.tags else None,
            self.anim("open_palms"),
            self.anim("nodding"),
            self.pose("right", "open_palm"),
            self.anim("tilt"),
            self.anim("slow_splash"),
            self.facial("interest"),
            self.anim("stretch_both_ways"),
        ]
        found = [c for c in candidates if c is not None]
        if not found:  # another robot: its animations in file order
            found = [
                f"<anim:{a};{n};1>"
                for a in self.arm_order
                for n in self.profile.agent_map[a].animations
            ][:6]
        return found


def _agent_of(tag: str) -> str | None:
    type_, _, rest = tag[1:-1].partition(":")
    return rest.split(";")[0] if type_ in ("anim", "pose") else None


def tag_narrative(
    narrative: str,
    *,
    profile: Profile,
    exhibit_id: str,
    exhibit_ids: Sequence[str] = (),
    words: OfflineWords | None = None,
    language: str = "en",
) -> str:
    """The narrative with rule-based tags from the profile's catalog (text unchanged)."""
    w = words if words is not None else OfflineWords.load(language)
    cat = _Catalog(profile)
    can_point = (
        "exh" in profile.tags
        and bool(exhibit_id)
        and (not exhibit_ids or exhibit_id in exhibit_ids)
    )
    variety = cat.variety()
    sentences = split_sentences(normalise(narrative))
    out: list[str] = []
    last_point = -1
    last_count = -10
    last_arm: str | None = None
    rotation = 0
    quiet = 0
    for index, sentence in enumerate(sentences):
        before: list[str] = []  # long actions: at the start of the sentence
        instant: list[tuple[int, str]] = []  # (char index, tag): right before their word
        if index < 2 and _find_cue(sentence, w.cues["greeting"]) is not None:
            wave = cat.anim("wave")
            if wave:
                before.append(wave)
            joy = cat.facial("joy")
            if joy:
                instant.append((0, joy))
        deixis = _find_cue(sentence, w.cues["deixis"])
        first_point = last_point < 0 and not before  # the first sentence after a greeting
        if can_point and (first_point or (deixis is not None and index - last_point >= 4)):
            before.insert(0, f"<exh:{exhibit_id}>")
            last_point = index
        if sentence.rstrip().endswith("?"):
            question = cat.facial("question")
            if question:
                instant.append((0, question))
        elif _is_enumeration(sentence, w) and index - last_count >= 3:
            count = cat.anim("count_on_fingers", avoid=last_arm)
            if count:
                before.append(count)
                last_count = index
        if not any(t.startswith("<facial:") for _, t in instant):
            hits = [
                (pos, mood)
                for mood in _SENTIMENTS
                if (pos := _find_cue(sentence, w.cues[mood])) is not None
            ]
            if hits:
                pos, mood = min(hits)
                face = cat.facial(mood)
                if face:
                    instant.append((pos, face))
        if not before and not instant:
            quiet += 1
            if quiet >= 2 and variety:
                gesture = variety[rotation % len(variety)]
                rotation += 1
                if _agent_of(gesture) == last_arm:
                    gesture = variety[rotation % len(variety)]
                    rotation += 1
                if cat.is_long(gesture):
                    before.append(gesture)
                else:
                    instant.append((0, gesture))
                quiet = 0
        else:
            quiet = 0
        for tag in before:
            agent = _agent_of(tag)
            if agent is not None and "arm" in agent:
                last_arm = agent
        out.append(_insert(sentence, before, instant))
    return " ".join(out)


def _is_enumeration(sentence: str, w: OfflineWords) -> bool:
    commas = sentence.count(",") + sentence.count(";")
    has_conjunction = _find_cue(sentence, w.cues["conjunction"]) is not None
    if commas >= 2 and has_conjunction:
        return True
    return _find_cue(sentence, w.cues["enumeration"]) is not None and commas >= 1


def _insert(sentence: str, before: Sequence[str], instant: Sequence[tuple[int, str]]) -> str:
    """The sentence with ``before`` tags at its start and each instant tag at its index."""
    text = sentence
    for pos, tag in sorted(instant, key=lambda item: item[0], reverse=True):
        if pos <= 0:
            continue
        text = f"{text[:pos]}{tag} {text[pos:]}"
    head = [*before, *(tag for pos, tag in instant if pos <= 0)]
    return " ".join([*head, text])


# --------------------------------------------------------------------------- stages


class OfflineStages:
    """:class:`~mentorguide.generation.stages.Stages` with no LLM: extract + rules."""

    name = "offline"
    model = "offline"
    base_url: str | None = None

    def __init__(self, folder: str | Path | None = None) -> None:
        self.folder = folder
        self.requests = 0

    def _words(self, ctx: StageContext) -> OfflineWords:
        return OfflineWords.load(ctx.params.language, self.folder)

    def _tagging(self, ctx: StageContext) -> dict[str, Any]:
        """What both offline taggers read of the context (multi-agent and baseline): the
        exhibits a tag may point at are the tour's only when there is a tour."""
        return {
            "profile": ctx.profile,
            "exhibit_id": ctx.exhibit_id,
            "exhibit_ids": ctx.exhibit_ids if ctx.tour is not None else (),
            "words": self._words(ctx),
        }

    def prompt_hashes(self, ctx: StageContext) -> dict[str, str]:
        """The offline generator's "prompt": its words file."""
        words = self._words(ctx)
        return {words.source: words.sha256}

    async def narrate(self, ctx: StageContext) -> str:
        return extract_narrative(
            ctx.description,
            length=ctx.params.length,
            style=ctx.params.style,
            audience=ctx.params.audience,
            title=ctx.exhibit_title,
            words=self._words(ctx),
        )

    async def fit_length(self, ctx: StageContext, previous: str, measured: int) -> str:
        return await self.narrate(ctx)  # the extract already aims at the tolerance

    async def tag(self, ctx: StageContext, narrative: str) -> str:
        return tag_narrative(narrative, **self._tagging(ctx))

    async def repair(
        self, ctx: StageContext, narrative: str, previous: str, problems: Sequence[str]
    ) -> str:
        return await self.tag(ctx, narrative)

    async def tag_baseline(self, ctx: StageContext, narrative: str) -> str:
        """The baseline annotation stage, offline (one emotion, one other tag a sentence)."""
        from mentorguide.generation.baseline import tag_baseline_narrative

        return tag_baseline_narrative(narrative, **self._tagging(ctx))

    async def repair_baseline(
        self, ctx: StageContext, narrative: str, previous: str, problems: Sequence[str]
    ) -> str:
        return await self.tag_baseline(ctx, narrative)
