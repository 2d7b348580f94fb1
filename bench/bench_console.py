"""Benchmark: what one console refresh costs, so polling /api/state at ~7 Hz stays cheap.

The page asks ``GET /api/state`` about every 150 ms (live) or every animation frame
while a replay plays; each answer is :func:`mentorguide.console.state_at` over the
events so far (index rebuilt when events arrived) plus its JSON. Measured on a played
MENTOR-1 exhibit (~640 events) and on a whole virtual-time tour of the bundled corpus
(~4000 events), at a time in the middle: index build, state from a built index, and
the full refresh (build + state + JSON). Reference in this process: ``json.dumps`` of
the trace's events (what a dumb endpoint that sent the whole trace would cost).
Target: a full refresh of the whole tour ≤ 25 ms (well under the 150 ms period).

Usage: ``python bench/bench_console.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

from mentorguide.console.state import Room, TraceIndex, state_at
from mentorguide.player.session import default_tour, run
from mentorguide.tour import bundled_corpus_path

__all__ = ["main"]


def _ms(fn: Callable[[], Any], runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000)
    return statistics.median(times)


def _tour_events() -> list[dict[str, Any]]:
    from mentorguide.clock import VirtualClock
    from mentorguide.guide import TourRunner
    from mentorguide.profile import load_profile
    from mentorguide.tour import load_corpus

    corpus = load_corpus(bundled_corpus_path())
    profile = load_profile("mentor1")

    async def go() -> list[dict[str, Any]]:
        from mentorguide.backends import open_backend
        from mentorguide.clock import LoopClock
        from mentorguide.player.speech import open_speech
        from mentorguide.trace import Trace

        clock = LoopClock()
        trace = Trace(clock.now)
        async with open_backend("sim", profile) as robot:
            runner = TourRunner(
                corpus, profile, robot, clock=clock, trace=trace, speech=open_speech("model", clock)
            )
            await runner.run()
        return trace.events

    return VirtualClock().run(go())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    runs = 5 if args.quick else 25
    room = Room.from_tour(default_tour())
    scenario = (bundled_corpus_path() / "mentor1_robot" / "scenario.txt").read_text("utf-8")
    cases = {"exhibit": run(scenario, tour=default_tour()).events}
    try:
        cases["tour"] = _tour_events()
    except Exception as exc:  # the tour API moved: still report the exhibit
        print(f"(tour case skipped: {exc})")
    print(
        f"{'case':<8} {'events':>6} {'dump ms':>8} {'index ms':>9} {'state ms':>9} "
        f"{'refresh ms':>11} {'× dump':>7}"
    )
    for name, events in cases.items():
        t = max(float(e.get("t", 0.0)) for e in events) / 2
        index = TraceIndex(events)
        dump = _ms(lambda ev=events: json.dumps(ev), runs)
        build = _ms(lambda ev=events: TraceIndex(ev), runs)
        state = _ms(lambda ix=index, t=t: state_at(ix, t, room), runs)
        full = _ms(lambda ev=events, t=t: json.dumps(state_at(TraceIndex(ev), t, room)), runs)
        print(
            f"{name:<8} {len(events):>6} {dump:>8.2f} {build:>9.2f} {state:>9.2f} "
            f"{full:>11.2f} {full / dump:>7.2f}"
        )


if __name__ == "__main__":
    main()
