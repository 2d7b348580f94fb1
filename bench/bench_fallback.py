"""Benchmark: with the LLM endpoint dead, how soon does the robot have a scenario in hand?

Measures, on this machine and in this process, the wall time from calling
``generate_or_fallback`` with an :class:`OpenAIChatClient` pointed at a closed local port
(connection refused) to the returned fallback scenario, for:

* ``stored``: a store holding a few scenarios of the exhibit (the closest one is played);
* ``base``: an empty store (the exhibit's hand-written ``scenario.txt`` is played);
* ``silent host``: a local socket that accepts connections and never answers, with a
  0.05 s timeout, for comparison: here the client's timeout bounds the wait (times
  1 + retries, plus backoff). Every request of this bench stays on 127.0.0.1;
* reference: ``fallback_scenario`` called directly (no LLM request at all), the floor.

The client runs with its default retry settings (``max_retries=3``, ``backoff=0.5``): a
refused connection is retried at most once, after 10 ms, because nothing is listening and
longer backoff would only delay the fallback. Each row is a fresh client (a CLI run).

Target (issue 6): dead endpoint → fallback scenario ≤ 100 ms.

Run: ``python bench/bench_fallback.py [--runs 30]``
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import statistics
import tempfile
import time
from collections.abc import Awaitable, Callable
from pathlib import Path

from mentorguide.generation import (
    OpenAIChatClient,
    ScenarioStore,
    fallback_scenario,
    generate_or_fallback,
)
from mentorguide.profile import load_profile
from mentorguide.tour import GenerationParams, bundled_corpus_path, load_corpus

TARGET_MS = 100.0


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _measure(fn: Callable[[], Awaitable[str]], runs: int) -> tuple[list[float], str]:
    samples: list[float] = []
    source = ""
    for _ in range(runs):
        t0 = time.perf_counter()
        source = await fn()
        samples.append((time.perf_counter() - t0) * 1000.0)
    return samples, source


async def _main(runs: int) -> int:
    profile = load_profile("mentor1")
    corpus = load_corpus(bundled_corpus_path())
    exhibit = corpus.get("mentor1_robot")
    asked = GenerationParams(length=1000, style="formal", audience="adults", language="en")
    dead = f"http://127.0.0.1:{_closed_port()}/v1"
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", 0))
    listener.listen(64)  # the kernel completes connections; nobody ever reads or answers
    silent = f"http://127.0.0.1:{listener.getsockname()[1]}/v1"
    with tempfile.TemporaryDirectory() as tmp:
        full = ScenarioStore(Path(tmp) / "full")
        empty = ScenarioStore(Path(tmp) / "empty")
        for length, style in ((800, "humorous"), (1100, "formal"), (1500, "formal")):
            full.save(
                exhibit.id,
                exhibit.scenario or "",
                GenerationParams(length=length, style=style, audience="adults"),
            )

        async def dead_llm(store: ScenarioStore, url: str = dead, timeout: float = 60.0) -> str:
            async with OpenAIChatClient(url, "gpt-4o", timeout=timeout) as llm:
                out = await generate_or_fallback(
                    exhibit, asked, client=llm, profile=profile, tour=corpus.tour, store=store
                )
            return out.source

        async def direct() -> str:
            out = await fallback_scenario(
                exhibit, asked, profile=profile, tour=corpus.tour, store=full
            )
            return out.source

        await dead_llm(full)  # warm imports and caches once
        rows = [
            ("reference: fallback_scenario, no LLM", *await _measure(direct, runs)),
            ("dead endpoint (refused), stored", *await _measure(lambda: dead_llm(full), runs)),
            ("dead endpoint (refused), base", *await _measure(lambda: dead_llm(empty), runs)),
            (
                "silent local host, timeout 0.05 s",
                *await _measure(lambda: dead_llm(full, silent, 0.05), max(3, runs // 10)),
            ),
        ]
    listener.close()
    reference = statistics.median(rows[0][1])
    print(f"fallback with the LLM endpoint dead ({runs} runs each; ms)")
    print(f"{'case':40} {'source':8} {'median':>8} {'p95':>8} {'max':>8} {'×ref':>7}")
    worst_refused = 0.0
    for name, samples, source in rows:
        ordered = sorted(samples)
        p95 = ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))]
        median = statistics.median(samples)
        if "refused" in name:
            worst_refused = max(worst_refused, p95)
        print(
            f"{name:40} {source:8} {median:8.2f} {p95:8.2f} {max(samples):8.2f} "
            f"{median / reference:7.1f}"
        )
    verdict = "OK" if worst_refused <= TARGET_MS else "MISSED"
    print(
        f"target: refused endpoint → scenario ≤ {TARGET_MS:.0f} ms (p95): {worst_refused:.1f} ms {verdict}"
    )
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--runs", type=int, default=30)
    args = parser.parse_args()
    return asyncio.run(_main(args.runs))


if __name__ == "__main__":
    raise SystemExit(main())
