"""Generate a scenario with no LLM at all, store it, and fall back when the LLM is down.

The offline generator (the embedded default) extracts a narrative of the requested length
from the exhibit's description and tags it by rules taken from the robot's catalog. The
scenario store keeps it atomically with a metadata sidecar. Then an OpenAI-compatible
client is pointed at a closed local port: the pipeline fails at once, and the robot plays
the stored scenario closest in parameters, saying which one and why.
"""

from __future__ import annotations

import asyncio
import os
import socket
import tempfile
from pathlib import Path

from mentorguide.generation import (
    OpenAIChatClient,
    ScenarioStore,
    generate_or_fallback,
    generate_scenario,
)
from mentorguide.profile import load_profile
from mentorguide.tour import GenerationParams, bundled_corpus_path, load_corpus


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def main() -> None:
    profile = load_profile("mentor1")
    corpus = load_corpus(bundled_corpus_path())
    exhibit = corpus.get("3d_printer_lab")
    out = Path(os.environ.get("MENTORGUIDE_EXAMPLE_OUT") or tempfile.mkdtemp())
    store = ScenarioStore(out / "scenarios")

    params = GenerationParams(length=600, style="humorous", audience="schoolchildren")
    result = await generate_scenario(
        exhibit, params, profile=profile, tour=corpus.tour, progress=lambda s: print(f"· {s}")
    )
    saved = store.save(exhibit.id, result.text, params, result.metadata())
    print(f"\n{result.text}\n")
    print(
        f"{result.narrative_chars} characters, {len(result.scenario.tags)} tags; saved: {saved.path}"
    )

    # The LLM is down: the closest stored scenario is played instead (same language and
    # style, length within tolerance, another audience).
    asked = GenerationParams(length=650, style="humorous", audience="adults")
    async with OpenAIChatClient(f"http://127.0.0.1:{_closed_port()}/v1", "gpt-4o") as llm:
        outcome = await generate_or_fallback(
            exhibit, asked, client=llm, profile=profile, tour=corpus.tour, store=store
        )
    print(f"\nwith the LLM down: {outcome.source}: {outcome.reason}")


if __name__ == "__main__":
    asyncio.run(main())
