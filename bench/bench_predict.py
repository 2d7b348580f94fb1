"""Benchmark: simulate before playing (not a test; prints a table).

Measures, in this process with everything warm (imports, profile, tour, parser cache):

* ``lint --simulate`` on a 2 KB scenario (the paper's listing), through the CLI entry
  point with output discarded — target (issue 13): <= 30 ms;
* ``mentorguide.predict.simulate`` alone on the same scenario, both systems;
* reference rows measured in the same run: plain ``lint`` (parse + validate + print)
  and one ``play --fast`` of the same file (what the simulation replaces: same code,
  plus the trace file), so the ratios say what simulation adds.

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
from mentorguide.predict import simulate
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus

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


if __name__ == "__main__":
    main()
