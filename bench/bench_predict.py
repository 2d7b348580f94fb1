"""Benchmark: simulate before playing (not a test; prints a table).

Measures, in this process with everything warm (imports, profile, tour, parser cache):

* ``lint --simulate`` on a 2 KB scenario (the paper's listing), through the CLI entry
  point with output discarded — target (issue 13): <= 30 ms;
* ``mentorguide.predict.simulate`` alone on the same scenario, both systems;
* reference rows measured in the same run: plain ``lint`` (parse + validate + print)
  and one ``play --fast`` of the same file (what the simulation replaces: same code,
  plus the trace file), so the ratios say what simulation adds;
* the generation repair loop (a scripted in-process LLM, so only mentorguide's own work
  is timed): two repair rounds whose answers keep one predicted conflict, with the
  simulation (``max_conflicts=0``, three answers simulated, then the local repair) and
  without it (``max_conflicts=None``, the reference); what conflict checking adds to a
  round is one simulation of the answer (measured alone), the local repair a few more.

Run: ``python bench/bench_predict.py [--repeat 30]``
"""

from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from mentorguide.cli import main as cli
from mentorguide.generation import ScriptedChatClient, generate_scenario
from mentorguide.generation.conflicts import predict_conflicts, repair_conflicts
from mentorguide.language import parse
from mentorguide.predict import simulate
from mentorguide.profile import load_profile
from mentorguide.tour import GenerationParams, bundled_corpus_path, load_corpus

_REPO = Path(__file__).resolve().parent.parent
_PAPER = _REPO.parent / "shared" / "paper" / "000_8b1df26e8d4c5b21.txt"


def _scenario() -> str:
    if _PAPER.is_file():
        src = _PAPER.read_text(encoding="utf-8")
        return src.split("\\begin{lstlisting}")[1].split("\\end{lstlisting}")[0].strip()
    corpus = load_corpus(bundled_corpus_path())
    return next(e.scenario for e in corpus.exhibits if e.scenario)


def _median(fn: Callable[[], object], n: int) -> float:
    fn()  # warm
    samples = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def _quiet(argv: list[str]) -> Callable[[], object]:
    def run() -> object:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            return cli(argv)

    return run


_NARRATIVE = (
    "Good afternoon and welcome! In front of you is Pixel, our small four-legged robot. "
    "It walks, trots and even jumps, and it keeps its balance on rough ground. Engineers use "
    "it to study how legs absorb impacts. Would you like to see it walk? Then please step a "
    "little closer and watch its feet."
)
_CONFLICTING = (
    "<anim:right_arm;wave;1> Good afternoon <anim:right_arm;beckon;1> and welcome! "
    "<exh:quadruped_robot> In front of you is Pixel, our small four-legged robot. "
    "<anim:left_arm;count_on_fingers;1> It walks, trots and even jumps, and it keeps its "
    "balance on rough ground. Engineers use it to study how legs absorb impacts. "
    "<facial:question> Would you like to see it walk? Then please step a little closer and "
    "<look:quadruped_robot> watch its feet."
)


def _generation(max_conflicts: int | None) -> Callable[[], object]:
    import asyncio

    corpus = load_corpus(bundled_corpus_path())
    params = GenerationParams(length=300, language="en")

    def run() -> object:
        client = ScriptedChatClient([_NARRATIVE] + [_CONFLICTING] * 3)
        return asyncio.run(
            generate_scenario(
                corpus.get("quadruped_robot"), params, client=client, tour=corpus.tour,
                max_repair_rounds=2, max_conflicts=max_conflicts,
            )
        )  # fmt: skip

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    text = _scenario()
    profile = load_profile("mentor1")
    tour = load_corpus(bundled_corpus_path()).tour
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "listing.txt"
        path.write_text(text, encoding="utf-8")
        trace = Path(tmp) / "t.jsonl"
        rows = [
            ("lint (reference)", _median(_quiet(["lint", str(path)]), args.repeat)),
            (
                "play --fast --trace (reference)",
                _median(
                    _quiet(
                        ["play", str(path), "--fast", "--quiet", "--repair", "--trace", str(trace)]
                    ),
                    args.repeat,
                ),
            ),
            ("lint --simulate", _median(_quiet(["lint", str(path), "--simulate"]), args.repeat)),
            (
                "lint --simulate --system baseline",
                _median(
                    _quiet(["lint", str(path), "--simulate", "--system", "baseline"]), args.repeat
                ),
            ),
            (
                "simulate() multiagent",
                _median(lambda: simulate(text, profile=profile, tour=tour), args.repeat),
            ),
            (
                "simulate() baseline",
                _median(
                    lambda: simulate(text, profile=profile, tour=tour, system="baseline"),
                    args.repeat,
                ),
            ),
        ]
    sim = simulate(text, profile=profile, tour=tour)
    print(
        f"scenario: {len(text.encode('utf-8'))} bytes, {sim.tags} tags, "
        f"{sim.duration:.1f} s of speech; {sim.summary()}"
    )
    lint_ref = rows[0][1]
    play_ref = rows[1][1]
    print(f"{'what':<36} {'median ms':>10} {'× lint':>8} {'× play':>8}")
    for name, seconds in rows:
        print(
            f"{name:<36} {seconds * 1e3:>10.2f} {seconds / lint_ref:>8.1f} "
            f"{seconds / play_ref:>8.2f}"
        )
    target = rows[2][1] * 1e3
    print(
        f"target lint --simulate <= 30 ms: {'met' if target <= 30 else 'NOT met'} ({target:.1f} ms)"
    )

    repeat = max(5, args.repeat // 3)
    without = _median(_generation(None), repeat)
    with_sim = _median(_generation(0), repeat)
    scenario = parse(_CONFLICTING, profile, tour)
    local = _median(lambda: repair_conflicts(scenario, profile, tour), repeat)
    one = _median(lambda: predict_conflicts(scenario, profile, tour), repeat)
    print()
    print("generation repair loop (scripted LLM, 2 repair rounds, 1 conflict kept by the LLM)")
    print(f"{'what':<44} {'median ms':>10} {'× ref':>8}")
    for name, seconds in (
        ("without simulation (reference)", without),
        ("with simulation (3 answers + local repair)", with_sim),
        ("local repair alone", local),
        ("added per round: simulate one answer", one),
    ):
        print(f"{name:<44} {seconds * 1e3:>10.2f} {seconds / without:>8.2f}")


if __name__ == "__main__":
    main()
