"""Prompt templates as editable files, loaded and filled with a checked set of keys.

The prompts are data, not code: ``mentorguide/prompts/<stage>.<language>.md`` holds a
``=== system ===`` and/or ``=== user ===`` section with ``{placeholder}`` fields, and
``words.<language>.txt`` holds the words that vary with the parameters (style, audience)
and the catalog's headings. A template may use only the keys in :data:`PROMPT_KEYS`; an
unknown key is an error that names the file, so a typo is found at load time rather
than sent to the LLM. Every template's SHA-256 goes into the scenario's metadata.
"""

from __future__ import annotations

import hashlib
import string
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from mentorguide.errors import GenerationError
from mentorguide.protocols import ChatMessage

__all__ = [
    "LANGUAGES",
    "OPTIONAL_STAGES",
    "PROMPT_KEYS",
    "STAGES",
    "WORD_KEYS",
    "PromptSet",
    "PromptTemplate",
    "bundled_prompts_path",
    "parse_words",
]

LANGUAGES: tuple[str, ...] = ("en", "ru")
"""Languages with shipped prompts."""

STAGES: tuple[str, ...] = ("narrative", "length", "tagging", "repair")
"""Prompt files per language: the two stages and their two follow-ups."""

OPTIONAL_STAGES: tuple[str, ...] = ("baseline",)
"""Prompt files a folder may leave out (then the bundled one is used): ``baseline``, the
paper's baseline annotation stage (one emotion and one other tag per sentence)."""

PROMPT_KEYS: frozenset[str] = frozenset(
    {
        "robot_name",
        "robot_description",
        "location",
        "language_name",
        "length",
        "min_length",
        "max_length",
        "style_text",
        "audience_text",
        "exhibit_title",
        "exhibit_id",
        "exhibit_ids",
        "description",
        "narrative",
        "catalog",
        "defaults",
        "measured",
        "direction",
        "problems",
        "question",
    }
)
"""The placeholders a template may use (``question``: the answer prompt's, see
:mod:`mentorguide.questions.answer`)."""

WORD_KEYS: frozenset[str] = frozenset(
    {
        "language_name",
        "default_location",
        "style.formal",
        "style.humorous",
        "audience.schoolchildren",
        "audience.adults",
        "audience.specialists",
        "direction.longer",
        "direction.shorter",
        "catalog.agent",
        "catalog.poses",
        "catalog.animations",
        "catalog.values",
        "catalog.priority",
        "catalog.duration",
        "catalog.instant",
        "catalog.long",
        "catalog.example",
        "catalog.targets.look",
        "catalog.targets.turn",
        "catalog.targets.exh",
        "catalog.targets.pause",
        "catalog.meaning.pose",
        "catalog.meaning.anim",
        "catalog.meaning.facial",
        "catalog.meaning.brows",
        "catalog.meaning.eyes",
        "catalog.meaning.look",
        "catalog.meaning.turn",
        "catalog.meaning.exh",
        "catalog.meaning.pause",
    }
)
"""The keys every ``words.<language>.txt`` must define."""

_SECTIONS = ("system", "user")


def bundled_prompts_path() -> Path:
    """The folder of prompt files shipped with the package."""
    return Path(str(resources.files("mentorguide").joinpath("prompts")))


@dataclass(frozen=True, slots=True)
class PromptTemplate:
    """One prompt file: its optional system part, its user part, and its hash."""

    name: str
    source: str
    system: str | None
    user: str
    sha256: str

    @classmethod
    def parse(cls, text: str, *, name: str, source: str) -> PromptTemplate:
        sections: dict[str, list[str]] = {}
        current: str | None = None
        for line in text.splitlines():
            stripped = line.strip()
            if stripped.startswith("===") and stripped.endswith("===") and len(stripped) > 6:
                label = stripped.strip("=").strip().lower()
                if label not in _SECTIONS:
                    raise GenerationError(
                        f"prompt {source}: unknown section '=== {label} ==='; "
                        f"expected '=== system ===' or '=== user ==='"
                    )
                current = label
                sections[current] = []
                continue
            if current is None:
                if stripped:
                    raise GenerationError(
                        f"prompt {source}: text before the first section; start the file with "
                        f"'=== system ===' or '=== user ==='"
                    )
                continue
            sections[current].append(line)
        if "user" not in sections:
            raise GenerationError(f"prompt {source}: no '=== user ===' section")
        for label, lines in sections.items():
            _check_keys("\n".join(lines), f"{source} ({label})")
        system = "\n".join(sections["system"]).strip() if "system" in sections else None
        return cls(
            name=name,
            source=source,
            system=system,
            user="\n".join(sections["user"]).strip(),
            sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(),
        )

    @property
    def keys(self) -> frozenset[str]:
        """Placeholders this template uses."""
        return _fields(self.system or "") | _fields(self.user)

    def render_system(self, values: Mapping[str, object]) -> str | None:
        return None if self.system is None else _fill(self.system, values, self.source)

    def render_user(self, values: Mapping[str, object]) -> str:
        return _fill(self.user, values, self.source)

    def messages(self, values: Mapping[str, object]) -> list[ChatMessage]:
        """The chat messages of this template (system first when there is one)."""
        out: list[ChatMessage] = []
        system = self.render_system(values)
        if system is not None:
            out.append(ChatMessage("system", system))
        out.append(ChatMessage("user", self.render_user(values)))
        return out


@dataclass(frozen=True, slots=True)
class PromptSet:
    """All prompt files of one language, plus its words."""

    language: str
    folder: Path
    templates: Mapping[str, PromptTemplate]
    words: Mapping[str, str]
    words_sha256: str

    @classmethod
    def load(cls, language: str, folder: str | Path | None = None) -> PromptSet:
        """Load ``<stage>.<language>.md`` for every stage and ``words.<language>.txt``."""
        root = Path(folder) if folder is not None else bundled_prompts_path()
        if not root.is_dir():
            raise GenerationError(f"prompts folder {root}: not found; pass an existing folder")
        templates: dict[str, PromptTemplate] = {}
        for stage in STAGES:
            path = root / f"{stage}.{language}.md"
            if not path.is_file():
                have = sorted({p.name.split(".")[1] for p in root.glob(f"{stage}.*.md")})
                raise GenerationError(
                    f"prompts folder {root}: no {path.name}; prompts exist for languages {have}. "
                    f"Add {path.name} (copy {stage}.en.md and translate it) or choose one of those"
                )
            templates[stage] = PromptTemplate.parse(
                path.read_text(encoding="utf-8"), name=stage, source=str(path)
            )
        for stage in OPTIONAL_STAGES:
            path = root / f"{stage}.{language}.md"
            if not path.is_file():
                path = bundled_prompts_path() / f"{stage}.{language}.md"
            if path.is_file():
                templates[stage] = PromptTemplate.parse(
                    path.read_text(encoding="utf-8"), name=stage, source=str(path)
                )
        words_path = root / f"words.{language}.txt"
        if not words_path.is_file():
            raise GenerationError(
                f"prompts folder {root}: no {words_path.name}; copy words.en.txt and translate it"
            )
        words_text = words_path.read_text(encoding="utf-8")
        words = parse_words(words_text, str(words_path))
        return cls(
            language=language,
            folder=root,
            templates=templates,
            words=words,
            words_sha256=hashlib.sha256(words_text.encode("utf-8")).hexdigest(),
        )

    def __getitem__(self, stage: str) -> PromptTemplate:
        return self.templates[stage]

    @property
    def hashes(self) -> dict[str, str]:
        """``file name -> sha256`` of every file of this set (for the metadata sidecar)."""
        out = {f"{t.name}.{self.language}.md": t.sha256 for t in self.templates.values()}
        out[f"words.{self.language}.txt"] = self.words_sha256
        return out


def _fields(text: str) -> frozenset[str]:
    names: set[str] = set()
    for _, field, _, _ in string.Formatter().parse(text):
        if field is not None:
            names.add(field)
    return frozenset(names)


def _check_keys(text: str, where: str) -> None:
    try:
        used = _fields(text)
    except ValueError as exc:
        raise GenerationError(
            f"prompt {where}: bad braces ({exc}); write a literal brace as '{{{{' or '}}}}'"
        ) from exc
    unknown = sorted(used - PROMPT_KEYS)
    if unknown:
        raise GenerationError(
            f"prompt {where}: unknown placeholder(s) {unknown}; a template may use "
            f"{sorted(PROMPT_KEYS)}"
        )


def _fill(template: str, values: Mapping[str, object], where: str) -> str:
    missing = sorted(_fields(template) - set(values))
    if missing:
        raise GenerationError(f"prompt {where}: no value for placeholder(s) {missing}")
    return template.format_map(dict(values))


def parse_words(text: str, where: str, required: frozenset[str] = WORD_KEYS) -> dict[str, str]:
    """Parse a ``key = text`` file (``#`` comments); every key in ``required`` must be there."""
    words: dict[str, str] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        key, sep, value = stripped.partition("=")
        if not sep:
            raise GenerationError(f"{where}:{number}: expected 'key = text', found {stripped!r}")
        words[key.strip()] = value.strip()
    missing = sorted(required - set(words))
    if missing:
        raise GenerationError(f"{where}: missing key(s) {missing}; every words file needs them")
    return words
