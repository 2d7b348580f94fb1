"""Benchmark: a whole 6-exhibit tour in virtual time (SPEC §10: "well under a second per
exhibit"; our target ≤ 50 ms wall per exhibit).

The bundled laboratory tour (intro, six exhibits with navigation between their stands,
outro) runs to ``tour_done`` on the full stack: behaviour tree (py_trees) → runner →
player → Dispatcher → SimRobot (navigation included), tour trace in memory, words
recorded as ``tour --fast`` does. Wall milliseconds, median of runs, per exhibit.
Reference in this process: the same eight scenarios played back to back with the
player alone (``Player.play`` on one robot, no tree, no navigation), so the ratio is
what the tour level adds. Also: the tour with a script of operator commands and faults
(pause/resume, skip, repeat, goto, a nav failure, a short robot loss).

Usage: ``python bench/bench_tour.py [--quick]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher
from mentorguide.guide import TourRunner, parse_fault
from mentorguide.language import parse
from mentorguide.operator import parse_script_entry
from mentorguide.player import Player
from mentorguide.player.speech import TimingModel
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus
from mentorguide.trace import Trace

__all__ = ["main"]

PROFILE = load_profile("mentor1")
CORPUS = load_corpus(bundled_corpus_path())
SCRIPT = [
    "5 pause",
    "9 resume",
    "120 skip",
    "200 pause",
    "204 resume",
    "260 repeat",
    "330 goto 3d_printer_lab",
]
FAULTS = ["nav-once:surgical_robot_model", "robot-lost:400:5"]


def _tour(script: list[str], faults: list[str]) -> Callable[[], int]:
    def run() -> int:
        tf = parse_fault(faults)
        tour = CORPUS.tour
        robot = SimRobot(
            PROFILE,
            nav_faults=tf.nav_faults(tour),
            base_speed=tour.base_speed,  # type: ignore[arg-type]
            base_turn_rate=tour.base_turn_rate,
        )

        async def go() -> int:
            clock = LoopClock()
            runner = TourRunner(
                CORPUS,
                PROFILE,
                robot,
                clock=clock,
                trace=Trace(clock.now),
                speech=TimingModel(clock, words=False),
                words=True,
                script=[parse_script_entry(s) for s in script],
                losses=tf.losses,
            )
            result = await runner.run()
            return len(result.records)

        return VirtualClock().run(go())

    return run


def _players_only() -> int:
    texts = [CORPUS.tour.intro.text or ""] if CORPUS.tour.intro else []  # type: ignore[union-attr]
    texts += [e.scenario or "" for e in CORPUS.exhibits]
    texts += [CORPUS.tour.outro.text or ""] if CORPUS.tour.outro else []  # type: ignore[union-attr]
    scenarios = [parse(t, PROFILE, CORPUS.tour) for t in texts]

    async def go() -> int:
        clock = LoopClock()
        robot = SimRobot(PROFILE)
        for s in scenarios:
            trace = Trace(clock.now)
            d = Dispatcher(PROFILE, robot, clock=clock, trace=trace, tour=CORPUS.tour, seed=0)
            await Player(
                d, TimingModel(clock, words=False), clock=clock, trace=trace, restart_clock=False
            ).play(s)
        return len(scenarios)

    return VirtualClock().run(go())


def _median_ms(fn: Callable[[], int], runs: int) -> float:
    fn()  # warm up (imports, caches)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer runs")
    args = parser.parse_args()
    runs = 3 if args.quick else 9
    n = len(CORPUS.tour.exhibits)
    reference = _median_ms(_players_only, runs)
    plain = _median_ms(_tour([], []), runs)
    steered = _median_ms(_tour(SCRIPT, FAULTS), runs)
    rows = [
        ("scenarios alone (reference: 8 x Player.play)", reference),
        ("tour, 6 exhibits (tree, navigation, trace)", plain),
        ("tour with operator script and faults", steered),
    ]
    print(f"bench_tour: virtual time, median of {runs} runs; {n} exhibits + intro + outro")
    print(f"  {'case':<48} {'wall ms':>9} {'ms/exhibit':>11} {'ratio':>7}")
    for name, ms in rows:
        print(f"  {name:<48} {ms:9.1f} {ms / n:11.1f} {ms / reference:7.2f}")
    verdict = "ok" if plain / n <= 50.0 else "OVER"
    print(f"  target: ≤ 50 ms wall per exhibit → {plain / n:.1f} ms ({verdict})")


if __name__ == "__main__":
    main()
