"""Benchmark: how fast the player runs in virtual time, how punctual it is in real time.

1. Virtual time: one ~70-second corpus scenario played to ``done`` on the full stack
   (timing model → player → Dispatcher → SimRobot, trace in memory), wall milliseconds
   (median of runs), with the speech reporting marks only (what the player needs) and
   the player recording pauses and words in the trace (what ``play --fast`` and the
   experiment do); also with the trace recording pauses only (``Player(words=False)``)
   and with the engine reporting every word live too (what a live view needs).
   Reference in this process: the bare timing-model replay; between them, the player
   with a do-nothing controller. Targets: ≤ 20 ms wall for the full stack (issue 3),
   ≤ 5 ms (issue 15; the trace byte-identical, tests/player/test_reference_traces.py).
   CPU time is shown too: on a shared machine wall time includes other processes.
2. Real time: cue lateness (request time − planned speech time) over ≥ 500 cues of a
   scenario with one tag per short word (about 37 ms apart), on the full stack.
   Reference in this process: bare ``loop.call_at`` timers at the same moments (the
   asyncio floor). Target: p99 ≤ 2 ms.

Usage: ``python bench/bench_player.py [--quick]`` (quick: fewer runs, 200 cues).
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import time
from pathlib import Path
from typing import Any

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, RealClock, VirtualClock
from mentorguide.control import Dispatcher
from mentorguide.language import Action, Scenario, parse
from mentorguide.player import Player
from mentorguide.player.speech import TimingModel
from mentorguide.player.speech.timing_model import replay_plan
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Tour, bundled_corpus_path, load_corpus
from mentorguide.trace import Trace

__all__ = ["full_play", "main", "pick_70s"]

_SHARED = Path(__file__).resolve().parents[2] / "shared" / "corpus"


class NullController:
    """Accepts every request and does nothing: isolates the player's own cost (and the
    player and speech alone, in bench_experiment's reference)."""

    def __init__(self) -> None:
        self.n = 0

    def activate(self) -> None:
        return None

    def request(self, action: Action, **_: Any) -> str:
        self.n += 1
        return f"a{self.n}"

    async def settle(self) -> None:
        return None

    async def stop(self) -> None:
        return None

    async def preempt(self) -> None:
        return None


def pick_70s(profile: Profile) -> tuple[str, Scenario, Tour, float]:
    corpus = load_corpus(_SHARED if (_SHARED / "tour.toml").is_file() else bundled_corpus_path())
    best: tuple[float, str, Scenario, float] | None = None
    for entry in corpus.exhibits:
        if entry.scenario is None:
            continue
        scenario = parse(entry.scenario, profile, corpus.tour)
        duration = (
            TimingModel(LoopClock()).plan(scenario.utterance(entry.exhibit.language)).duration
        )
        score = abs(duration - 70.0)
        if best is None or score < best[0]:
            best = (score, entry.id, scenario, duration)
    assert best is not None
    return best[1], best[2], corpus.tour, best[3]


def full_play(
    profile: Profile,
    scenario: Scenario,
    tour: Tour,
    *,
    words: bool = False,
    record_words: bool = True,
) -> None:
    """One play on the full stack in virtual time: the issue-15 unit (also counted in
    instructions by bench_instructions.py)."""

    async def go() -> None:
        clock = LoopClock()
        trace = Trace(clock.now)
        d = Dispatcher(profile, SimRobot(profile), clock=clock, trace=trace, tour=tour, seed=0)
        speech = TimingModel(clock, words=words)  # the player needs only the marks
        player = Player(d, speech, clock=clock, trace=trace, words=record_words)
        await player.play(scenario)

    VirtualClock().run(go())


def _virtual(profile: Profile, scenario: Scenario, tour: Tour, runs: int) -> dict[str, float]:
    def full(words: bool = False, record_words: bool = True) -> None:
        full_play(profile, scenario, tour, words=words, record_words=record_words)

    def full_pauses_only() -> None:
        full(record_words=False)

    def full_words() -> None:
        full(words=True)

    def player_only() -> None:
        async def go() -> None:
            clock = LoopClock()
            trace = Trace(clock.now)
            speech = TimingModel(clock, words=False)
            player = Player(NullController(), speech, clock=clock, trace=trace, words=False)
            await player.play(scenario)

        VirtualClock().run(go())

    def replay() -> None:
        async def go() -> None:
            clock = LoopClock()
            plan = TimingModel(clock).plan(scenario.utterance())
            await replay_plan(clock, plan, lambda e: None, words=False)

        VirtualClock().run(go())

    out: dict[str, float] = {}
    for name, fn in (
        ("full stack", full),
        ("full stack, trace w/o words", full_pauses_only),
        ("full stack + live words", full_words),
        ("player + null controller", player_only),
        ("timing-model replay", replay),
    ):
        fn()  # warm up
        times = []
        cpu = []
        for _ in range(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            times.append((time.perf_counter() - t0) * 1000)
            cpu.append((time.process_time() - c0) * 1000)
        out[name] = statistics.median(times)
        out[name + " cpu"] = statistics.median(cpu)
    return out


def virtual_target(runs: int = 21) -> dict[str, float]:
    """Issue 15's row: the ~70 s corpus scenario with words in the trace, full stack in
    virtual time, median wall and CPU milliseconds (for bench/run_all.py)."""
    profile = load_profile("mentor1")
    _, scenario, tour, duration = pick_70s(profile)
    virtual = _virtual(profile, scenario, tour, runs)
    return {
        "wall_ms": virtual["full stack"],
        "cpu_ms": virtual["full stack cpu"],
        "words_ratio": virtual["full stack"] / virtual["full stack, trace w/o words"],
        "duration_s": duration,
    }


def _dense_scenario(profile: Profile, cues: int) -> Scenario:
    tags = [
        "<facial:joy>",
        "<eyes:warm>",
        "<brows:up>",
        "<look:listener>",
        "<facial:neutral>",
        "<eyes:bright>",
    ]
    words = ["go", "at", "to", "by", "up", "on"]
    body = " ".join(f"{tags[i % len(tags)]} {words[i % len(words)]}" for i in range(cues))
    return parse(body, profile)


def _quantiles(values: list[float]) -> tuple[float, float, float]:
    ordered = sorted(values)
    p50 = ordered[len(ordered) // 2]
    p99 = ordered[min(len(ordered) - 1, round(0.99 * (len(ordered) - 1)))]
    return p50, p99, ordered[-1]


def _real_time(profile: Profile, cues: int) -> dict[str, tuple[float, float, float, int]]:
    scenario = _dense_scenario(profile, cues)

    async def player_run() -> list[float]:
        clock = LoopClock()
        trace = Trace(clock.now)
        d = Dispatcher(profile, SimRobot(profile), clock=clock, trace=trace, seed=0)
        speech = TimingModel(clock, speed=7.0)
        await Player(d, speech, clock=clock, trace=trace).play(scenario)
        return [
            (e["t"] - e["planned_t"]) * 1000
            for e in trace.events
            if e["event"] == "request" and e.get("planned_t") is not None
        ]

    plan = TimingModel(LoopClock(), speed=7.0).plan(scenario.utterance())
    moments = sorted(e.t for e in plan.marks)

    async def timers() -> list[float]:
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        late: list[float] = []
        done = asyncio.Event()
        remaining = [len(moments)]

        def fire(at: float) -> None:
            late.append((loop.time() - at) * 1000)
            remaining[0] -= 1
            if remaining[0] == 0:
                done.set()

        for m in moments:
            loop.call_at(t0 + m, fire, t0 + m)
        await done.wait()
        return late

    out: dict[str, tuple[float, float, float, int]] = {}
    for name, fn in (("player, full stack", player_run), ("bare loop.call_at", timers)):
        values: list[float] = RealClock().run(fn())
        out[name] = (*_quantiles(values), len(values))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer runs, 200 cues")
    args = parser.parse_args(argv)
    profile = load_profile("mentor1")

    exhibit, scenario, tour, duration = pick_70s(profile)
    runs = 5 if args.quick else 21
    virtual = _virtual(profile, scenario, tour, runs)
    print(
        f"1. virtual time: '{exhibit}' ({duration:.1f} s of speech, {len(scenario.tags)} tags), median of {runs} runs"
    )
    print(f"   {'what':<28} {'wall ms':>9} {'cpu ms':>8} {'× reference':>12}")
    ref = virtual["timing-model replay"]
    for name, ms in virtual.items():
        if name.endswith(" cpu"):
            continue
        print(f"   {name:<28} {ms:9.2f} {virtual[name + ' cpu']:8.2f} {ms / ref:12.1f}")
    full_ms = virtual["full stack"]
    print(
        f"   words in the trace cost {full_ms / virtual['full stack, trace w/o words']:.2f}× "
        "the trace without them"
    )
    for target, issue in ((20.0, "issue 3"), (5.0, "issue 15")):
        verdict = "meets" if full_ms <= target else "MISSES"
        print(
            f"   target ≤ {target:g} ms for the full stack ({issue}): {verdict} "
            f"({full_ms:.2f} ms wall, {virtual['full stack cpu']:.2f} ms CPU, "
            f"{duration / (full_ms / 1000):.0f}× faster than real time)"
        )

    cues = 200 if args.quick else 600
    real = _real_time(profile, cues)
    print()
    print(f"2. real time: cue lateness (actual − planned), {cues} cues ~37 ms apart")
    print(f"   {'what':<22} {'n':>5} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} {'p99 × ref':>10}")
    ref_p99 = real["bare loop.call_at"][1]
    for name, (p50, p99, mx, n) in real.items():
        ratio = p99 / ref_p99 if ref_p99 > 0 else float("nan")
        print(f"   {name:<22} {n:5d} {p50:8.3f} {p99:8.3f} {mx:8.3f} {ratio:10.2f}")
    p99 = real["player, full stack"][1]
    print(f"   target p99 ≤ 2 ms: {'meets' if p99 <= 2.0 else 'misses'} ({p99:.3f} ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
