"""Benchmark: the whole paper experiment on the shared corpus, 5 seeds, wall time.

Does what ``mentorguide experiment ../shared/corpus --seeds 5 --out DIR`` does (parse
both scenario files of every exhibit, play each on its system through the player, the
timing model and the simulated robot in virtual time, check every trace against the
SPEC invariants, compute the metrics, write traces, CSVs and the HTML report), and
breaks the time down. Ratios are against the target (5 s) and against the simulated
time (how many times faster than real time the experiment runs) and against a
reference run in this process: the same 60 scenario plays through the same player and
speech timing model with a null controller that accepts every tag and does nothing, so
the ratio is what the two controllers, the simulated robot and the tracing add.

Issue 15's row: the bundled corpus, 5 seeds, in process (play, check, metrics; no
files), ≤ 0.5 s; wall and CPU seconds (on a shared machine wall includes others' load).

Usage: ``python bench/bench_experiment.py [--seeds N] [--corpus DIR]``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from bench_player import NullController  # bench/ is on sys.path (run directly or by run_all)

from mentorguide.clock import VirtualClock
from mentorguide.control import check_trace
from mentorguide.experiment.metrics import compute_metrics
from mentorguide.experiment.report import render_report, write_report
from mentorguide.experiment.runner import SYSTEMS, run_experiment
from mentorguide.language import parse
from mentorguide.player.player import Player
from mentorguide.player.speech import TimingModel
from mentorguide.profile import load_profile
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus
from mentorguide.trace import Trace

__all__ = ["main"]

TARGET_S = 5.0


def _reference(corpus: Corpus, seeds: int) -> float:
    """Wall seconds for the same plays with the null controller."""
    profile = load_profile("mentor1")
    scenarios = [
        (parse(text or "", profile, corpus.tour), item.exhibit.language)
        for item in corpus.exhibits
        for text in (item.baseline, item.scenario)
    ]
    clock = VirtualClock()

    async def main() -> None:
        for _ in range(seeds):
            for scenario, language in scenarios:
                trace = Trace(clock.now)
                player = Player(NullController(), TimingModel(clock), clock=clock, trace=trace)
                await player.play(scenario, language=language)

    t = time.perf_counter()
    clock.run(main())
    return time.perf_counter() - t


ISSUE15_TARGET_S = 0.5
"""Issue 15: ``mentorguide experiment`` on the bundled corpus, 5 seeds, in process."""


def in_process(seeds: int = 5, repeat: int = 3) -> dict[str, float]:
    """Issue 15's row: :func:`run_experiment` on the bundled corpus (play, check, metrics;
    no files), best wall and CPU seconds of ``repeat`` (for bench/run_all.py)."""
    profile = load_profile("mentor1")
    corpus = load_corpus(bundled_corpus_path())
    walls, cpus = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        run_experiment(corpus, profile, seeds=seeds)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return {"wall_s": min(walls), "cpu_s": min(cpus), "runs": len(corpus.exhibits) * 2 * seeds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    shared = Path(__file__).resolve().parent.parent.parent / "shared" / "corpus"
    parser.add_argument(
        "--corpus",
        type=Path,
        default=shared if (shared / "tour.toml").is_file() else bundled_corpus_path(),
    )
    args = parser.parse_args()
    profile = load_profile("mentor1")
    corpus = load_corpus(args.corpus)

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        result = run_experiment(corpus, profile, seeds=args.seeds, out=tmp)
        write_report(result, profile, tmp, corpus_name=corpus.tour.name)
        whole = time.perf_counter() - t
        report_kb = (Path(tmp) / "report.html").stat().st_size / 1024

    t = time.perf_counter()
    bare = run_experiment(corpus, profile, seeds=args.seeds, check=False)
    sim_only = time.perf_counter() - t

    events = [list(r.events) for r in result.runs]
    t = time.perf_counter()
    for ev in events:
        compute_metrics(ev, profile)
    metrics_s = time.perf_counter() - t
    t = time.perf_counter()
    for ev in events:
        check_trace(ev, profile)
    check_s = time.perf_counter() - t
    t = time.perf_counter()
    render_report(result, profile)
    report_s = time.perf_counter() - t

    reference = _reference(corpus, args.seeds)

    runs = len(result.runs)
    assert runs == len(corpus.exhibits) * len(SYSTEMS) * args.seeds
    simulated = sum(r.metrics.duration_s for r in result.runs)
    per_run = [r.wall_s * 1000 for r in bare.runs]
    n_events = sum(len(ev) for ev in events)
    print(
        f"experiment on {args.corpus} ({len(corpus.exhibits)} exhibits × {args.seeds} seeds × 2 systems = {runs} runs, {n_events} trace events)"
    )
    print()
    rows = [
        (
            "whole experiment (CLI --out)",
            whole,
            f"{whole / TARGET_S:.2f} × target {TARGET_S:.0f} s",
        ),
        ("  runs + metrics, no check/out", sim_only, f"{simulated / sim_only:,.0f} × real time"),
        (
            "  reference: null controller",
            reference,
            f"runs = {sim_only / reference:.1f} × reference",
        ),
        ("  compute_metrics, all traces", metrics_s, f"{metrics_s / runs * 1000:.2f} ms/trace"),
        ("  check_trace, all traces", check_s, f"{check_s / runs * 1000:.2f} ms/trace"),
        ("  render_report (HTML)", report_s, f"{report_kb:,.0f} KiB"),
    ]
    w = max(len(r[0]) for r in rows)
    print(f"{'phase':<{w}}  {'wall s':>8}  ratio")
    for name, secs, ratio in rows:
        print(f"{name:<{w}}  {secs:8.3f}  {ratio}")
    print()
    print(
        f"per run: p50 {statistics.median(per_run):.1f} ms, max {max(per_run):.1f} ms; "
        f"simulated {simulated:.0f} s of scenarios in {sim_only:.2f} s wall"
    )
    print(f"target ≤ {TARGET_S:.0f} s wall: {'met' if whole <= TARGET_S else 'NOT met'}")
    r = in_process(args.seeds)
    verdict = "meets" if r["wall_s"] <= ISSUE15_TARGET_S else "MISSES"
    print(
        f"issue 15: bundled corpus, {args.seeds} seeds, in process ({r['runs']:.0f} runs): "
        f"{r['wall_s']:.3f} s wall, {r['cpu_s']:.3f} s CPU "
        f"({r['wall_s'] / ISSUE15_TARGET_S:.2f} × target {ISSUE15_TARGET_S} s) {verdict}"
    )


if __name__ == "__main__":
    main()
