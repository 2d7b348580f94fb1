"""The experiment's scenarios, from exhibit descriptions alone (SPEC §8, ``--generate``).

:func:`prepare_scenarios` makes, for each exhibit of a corpus, **one narrative**, then
both the multi-agent scenario and the baseline scenario from that same narrative
(:func:`~mentorguide.generation.generate_scenario`, ``format="baseline"`` with
``narrative=``), offline or with an LLM. Both are saved in a
:class:`~mentorguide.generation.ScenarioStore`; on a rerun with the same parameters the
store answers and no stage is asked anything (a baseline missing beside a stored
multi-agent scenario is made from the narrative in its metadata). A corpus folder with
only ``tour.toml`` and, per exhibit, ``meta.toml`` and ``description.txt`` is enough.

:func:`corpus_scenarios` is the other source: the corpus's own ``scenario.txt`` and
``baseline.txt``. Either way each scenario comes with a :class:`ScenarioSource` saying
where it came from, for the report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mentorguide.errors import GenerationError, ScenarioError
from mentorguide.generation import OfflineStages, ScenarioStore, generate_scenario
from mentorguide.generation.repair_loop import Format, GenerationResult
from mentorguide.profile import Profile
from mentorguide.protocols import ChatClient
from mentorguide.tour import Corpus, CorpusExhibit

__all__ = ["ScenarioSource", "corpus_scenarios", "prepare_scenarios"]

_SYSTEM_FORMAT: dict[str, Format] = {"multiagent": "multiagent", "baseline": "baseline"}


@dataclass(frozen=True)
class ScenarioSource:
    """One scenario of the experiment and where it came from.

    ``origin``: ``corpus`` (the folder's file), ``generated`` (made in this run) or
    ``store`` (made before, read back). ``generator``: ``offline``, ``llm:MODEL`` or
    ``hand-written``. ``path`` is the file it was read from or saved to.
    """

    exhibit: str
    system: str
    text: str
    origin: str
    generator: str
    path: str | None = None
    conflicts_after: int | None = None

    def describe(self) -> str:
        where = f" ({self.path})" if self.path else ""
        if self.origin == "corpus":
            return f"hand-written{where}"
        verb = "generated" if self.origin == "generated" else "from the store, generated"
        extra = (
            f", {self.conflicts_after} predicted conflict(s) left"
            if self.conflicts_after is not None
            else ""
        )
        return f"{verb} by {self.generator}{extra}{where}"

    def to_json(self) -> dict[str, Any]:
        return {
            "origin": self.origin,
            "generator": self.generator,
            "path": self.path,
            "conflicts_after": self.conflicts_after,
        }


Sources = dict[tuple[str, str], ScenarioSource]


def corpus_scenarios(corpus: Corpus) -> Sources:
    """The corpus's own ``scenario.txt`` (multi-agent) and ``baseline.txt`` per exhibit."""
    out: Sources = {}
    for item in corpus.exhibits:
        for system, name in (("multiagent", "scenario.txt"), ("baseline", "baseline.txt")):
            text = item.scenario if system == "multiagent" else item.baseline
            if text is None:
                raise ScenarioError(
                    f"corpus {item.folder}: no {name}; every exhibit folder needs scenario.txt "
                    "and baseline.txt, or run the experiment with --generate offline|openai to "
                    "make both from description.txt"
                )
            out[(item.id, system)] = ScenarioSource(
                item.id, system, text, "corpus", "hand-written", str(item.folder / name)
            )
    return out


async def prepare_scenarios(
    corpus: Corpus,
    profile: Profile,
    store: ScenarioStore,
    *,
    client: ChatClient | None = None,
    max_conflicts: int | None = 0,
    progress: Callable[[str], None] | None = None,
) -> Sources:
    """Both scenarios of every exhibit from its description (module docs). ``client``:
    an LLM (an open :class:`~mentorguide.generation.OpenAIChatClient`); ``None``: offline."""
    say = progress or (lambda _line: None)
    out: Sources = {}
    for item in corpus.exhibits:
        if not item.description.strip():
            raise ScenarioError(
                f"corpus {item.folder}: no description.txt (or it is empty); --generate makes "
                "the scenarios from each exhibit's description"
            )
        narrative: str | None = None
        for system in ("multiagent", "baseline"):
            fmt = _SYSTEM_FORMAT[system]
            stored = store.load(item.id, item.generation, fmt)
            if stored is not None:
                meta = stored.metadata
                narrative = narrative or _str(meta.get("narrative"))
                conflicts = meta.get("conflicts") or {}
                out[(item.id, system)] = ScenarioSource(
                    item.id, system, stored.read_text(), "store",
                    str(meta.get("generator", "?")), str(stored.path),
                    conflicts.get("after") if isinstance(conflicts, dict) else None,
                )  # fmt: skip
                say(f"{item.id} {system}: from the store ({stored.path})")
                continue
            result = await _generate(item, corpus, profile, client, max_conflicts, fmt, narrative)
            narrative = result.narrative
            saved = store.save(item.id, result.text, item.generation, result.metadata(), kind=fmt)
            out[(item.id, system)] = ScenarioSource(
                item.id, system, result.text, "generated", result.generator, str(saved.path),
                result.conflicts.get("after") if result.conflicts else None,
            )  # fmt: skip
            say(f"{item.id} {system}: generated by {result.generator} ({saved.path})")
    return out


async def _generate(
    item: CorpusExhibit,
    corpus: Corpus,
    profile: Profile,
    client: ChatClient | None,
    max_conflicts: int | None,
    fmt: Format,
    narrative: str | None,
) -> GenerationResult:
    try:
        return await generate_scenario(
            item,
            client=client,
            stages=None if client is not None else OfflineStages(),
            profile=profile,
            tour=corpus.tour,
            max_conflicts=max_conflicts,
            format=fmt,
            narrative=narrative,
        )
    except GenerationError as exc:
        raise GenerationError(f"experiment: exhibit '{item.id}' ({fmt}): {exc}") from exc


def _str(value: object) -> str | None:
    return value if isinstance(value, str) and value.strip() else None
