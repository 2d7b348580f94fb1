"""Benchmark: conflict decisions per second and request latency of the agent forest.

Runs random request streams through the real :class:`~mentorguide.control.Dispatcher`
(policy, forest, defaults, in-memory trace) in virtual time, on MENTOR-1 and on
synthetic forests of 10, 100 and 1000 agents with trees up to 10 deep, against an
actuator that just waits out each command's duration. Reports per forest:

- ``req/s``: requests decided per second of wall time spent inside ``request()``;
- ``p50``/``p99``: latency of one ``request()`` call in microseconds, and the medians
  of requests that start executing and of those that are only decided (ignore/delay);
- ``warm``: microseconds of one request repeated in the busy forest (always ignored),
  the decision with its trace events and nothing else;
- ``resolve/s``: bare :func:`~mentorguide.control.resolve` calls per second on the
  forest's live index (the pure policy alone);
- ``scan/s`` and ``×``: the same decisions by a reference in this process that finds the
  conflicting set by scanning every live action (no resource index), and how many
  times faster the indexed policy is.

Target: ≥ 50 000 requests/s on MENTOR-1; cost growing with depth, not with agents.
Usage: ``python bench/bench_control.py [--quick]``.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import time
from collections.abc import Callable
from typing import Any

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher
from mentorguide.control.policy import Entry, Request, resolve
from mentorguide.language.actions import Action, Anim, Pose
from mentorguide.profile import Profile, load_profile, profile_from_dict
from mentorguide.protocols import Command, ProgressCallback
from mentorguide.trace import Trace

__all__ = ["main"]


class _WaitingActuator:
    """Completes each command after its duration, with no progress callbacks."""

    async def perform(self, command: Command, on_progress: ProgressCallback) -> None:
        await asyncio.sleep(command.duration)

    async def aclose(self) -> None:
        return None


def _synthetic(n_agents: int, depth: int, seed: int = 0) -> Profile:
    """Trees of at most ``depth`` levels, filled breadth-first with ``n_agents`` agents."""
    rng = random.Random(seed)
    agents: list[dict[str, Any]] = []
    level: dict[int, int] = {}
    children: dict[int, int] = {}
    for i in range(n_agents):
        candidates = [j for j in range(max(0, i - 40), i) if level[j] < depth - 1]
        parent = rng.choice(candidates) if candidates and rng.random() < 0.9 else None
        level[i] = 0 if parent is None else level[parent] + 1
        if parent is not None:
            children[parent] = children.get(parent, 0) + 1
        agents.append({"name": f"g{i}", "parent": f"g{parent}" if parent is not None else None})
    for i, agent in enumerate(agents):
        if agent["parent"] is None:
            del agent["parent"]
        agent["poses"] = ["neutral", "up"]
        agent["animations"] = {"g": rng.choice([0.5, 1.0, 2.0])}
        if i not in children:
            agent["resources"] = [f"r{i}"]
            agent["default"] = f"pose:g{i};neutral"
            agent["default_delay"] = 5.0
    data = {
        "robot": {"name": f"synthetic-{n_agents}"},
        "tags": {"pose": {"priority": 2, "duration": 1.0}, "anim": {"priority": 3}},
        "agent": agents,
    }
    return profile_from_dict(data, source=f"<synthetic {n_agents}>")


def _actions(profile: Profile) -> list[Action]:
    acts: list[Action] = []
    for spec in profile.agents:
        acts += [Pose(agent=spec.name, name=p) for p in spec.poses]
        acts += [Anim(agent=spec.name, name=a) for a in spec.animations]
    return acts


def _scan_conflicts(request: Request, alive: list[Entry]) -> list[Entry]:
    """Reference: the conflicting set by scanning every live action."""
    skip = request.ancestors if request.from_parent else frozenset()
    needed = frozenset(request.resources)
    return [
        e
        for e in alive
        if e.agent in request.scope and e.agent not in skip and e.resources & needed
    ]


def _bench_forest(profile: Profile, n_requests: int, seed: int = 0) -> dict[str, float]:
    rng = random.Random(seed)
    actions = _actions(profile)
    stream = [
        (rng.choice(actions), rng.choice([None, None, None, 1, 4])) for _ in range(n_requests)
    ]
    latencies: list[float] = []
    started: list[float] = []
    decided: list[float] = []
    policy: dict[str, float] = {}

    async def body() -> None:
        clock = LoopClock()
        clock.start()
        d = Dispatcher(profile, _WaitingActuator(), clock=clock, trace=Trace(), seed=seed)
        d.activate()
        forest = d.forest
        perf = time.perf_counter
        for i, (action, priority) in enumerate(stream):
            if i % 8 == 0:
                await asyncio.sleep(0.05)
            t0 = perf()
            aid = d.request(action, priority=priority)
            dt = perf() - t0
            latencies.append(dt)
            run = forest.alive.get(aid)
            (started if run is not None and run.started is not None else decided).append(dt)
        # one decision in the warm, busy forest: the same request again and again (ignored)
        leaf = next(a.name for a in profile.agents if a.resources and a.animations)
        blocker = Anim(agent=leaf, name=next(iter(profile.agent_map[leaf].animations)))
        d.request(blocker, priority=50)
        t0 = perf()
        for _ in range(5000):
            d.request(blocker)
        policy["warm_us"] = (perf() - t0) / 5000 * 1e6
        # the pure policy alone, on the live index, against the scanning reference
        reqs = []
        for action, priority in stream[:2000]:
            agent = action.agent  # type: ignore[union-attr]
            reqs.append(
                Request(
                    agent,
                    priority if priority is not None else 2,
                    forest._sorted_resources[agent],
                    "scenario",
                    forest._scope[agent],
                    forest._ancestors[agent],
                )
            )
        now = clock.now()
        holders: Any = forest.holders
        t0 = perf()
        for r in reqs:
            resolve(r, holders, now=now, stopped=False)
        policy["resolve"] = len(reqs) / (perf() - t0)
        alive: list[Entry] = list(forest.alive.values())
        t0 = perf()
        for r in reqs:
            found = _scan_conflicts(r, alive)
            resolve(r, {res: found for res in r.resources}, now=now, stopped=False)
        policy["scan"] = len(reqs) / (perf() - t0)
        policy["alive"] = len(alive)
        await d.stop()

    VirtualClock().run(body)
    lat = sorted(latencies)
    return {
        "agents": len(profile.agents),
        "res": statistics.mean(len(profile.subtree_resources[a.agent]) for a, _ in stream),  # type: ignore[union-attr]
        "depth": 1 + max(len(a) for a in profile.ancestors.values()),
        "req_s": len(lat) / sum(lat),
        "p50_us": statistics.median(lat) * 1e6,
        "p99_us": lat[int(len(lat) * 0.99)] * 1e6,
        "p50_start_us": statistics.median(started) * 1e6 if started else 0.0,
        "p50_other_us": statistics.median(decided) * 1e6 if decided else 0.0,
        "started": len(started) / len(lat),
        **policy,
    }


def request_ratios(rounds: int = 3000) -> dict[str, float]:
    """Issue 15's rows (for bench/run_all.py): see :func:`_bench_ratios`."""
    return _bench_ratios(rounds)


def _bench_ratios(rounds: int, actuator: str = "sim") -> dict[str, float]:
    """Issue 15's targets on MENTOR-1, in one virtual loop: the median of a request that
    starts an action (five agents, each free: decision, command, its execution, a
    deadline timer, two trace events) and of one that is ignored (the same request
    again at once), each against a bare ``loop.call_soon`` round trip (future,
    callback, await) measured in the same loop and run.

    ``actuator``: ``sim``, the simulated robot (the default backend, what ``play
    --fast``, ``lint --simulate`` and the experiment drive; its motions run on loop
    callbacks), or ``task``, an actuator that only sleeps each command's duration in
    ``perform`` (any other backend's path: a task per action)."""
    profile = load_profile("mentor1")
    from mentorguide.language import parse_action

    actions = [
        parse_action(t, profile)
        for t in (
            "anim:right_arm;wave;1",
            "anim:left_arm;wave;1",
            "anim:head;nodding;1",
            "facial:joy",
            "turn:30",
        )
    ]
    started: list[float] = []
    ignored: list[float] = []
    reference: list[float] = []

    async def body() -> None:
        clock = LoopClock()
        clock.start()
        body_actuator = SimRobot(profile) if actuator == "sim" else _WaitingActuator()
        d = Dispatcher(profile, body_actuator, clock=clock, trace=Trace(), seed=0)
        d.activate()
        loop = asyncio.get_running_loop()
        perf = time.perf_counter
        for _ in range(rounds):
            for action in actions:
                t0 = perf()
                d.request(action)
                started.append(perf() - t0)
                t0 = perf()
                d.request(action)
                ignored.append(perf() - t0)
            await asyncio.sleep(5.0)
            for _ in range(len(actions)):
                t0 = perf()
                fut = loop.create_future()
                loop.call_soon(fut.set_result, None)
                await fut
                reference.append(perf() - t0)
        await d.stop()

    VirtualClock().run(body)
    stock: list[float] = []

    async def stock_body() -> None:
        loop = asyncio.get_running_loop()
        perf = time.perf_counter
        for _ in range(rounds * len(actions)):
            t0 = perf()
            fut = loop.create_future()
            loop.call_soon(fut.set_result, None)
            await fut
            stock.append(perf() - t0)

    asyncio.run(stock_body())
    return {
        "started_us": statistics.median(started) * 1e6,
        "ignored_us": statistics.median(ignored) * 1e6,
        "call_soon_us": statistics.median(reference) * 1e6,
        "stock_call_soon_us": statistics.median(stock) * 1e6,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="fewer requests (a smoke run)")
    args = parser.parse_args(argv)
    n = 3000 if args.quick else 20000
    cases: list[tuple[str, Callable[[], Profile]]] = [
        ("MENTOR-1", lambda: load_profile("mentor1")),
        ("synthetic 10 (depth 10)", lambda: _synthetic(10, 10)),
        ("synthetic 100 (depth 10)", lambda: _synthetic(100, 10)),
        ("synthetic 1000 (depth 2)", lambda: _synthetic(1000, 2)),
        ("synthetic 1000 (depth 5)", lambda: _synthetic(1000, 5)),
        ("synthetic 1000 (depth 10)", lambda: _synthetic(1000, 10)),
    ]
    rows = [(name, _bench_forest(make(), n)) for name, make in cases]
    ref = rows[0][1]
    header = (
        f"{'forest':<27}{'agents':>7}{'depth':>6}{'res':>6}{'live':>6}{'req/s':>10}{'p50 µs':>8}"
        f"{'p99 µs':>8}{'start%':>7}{'p50 st':>7}{'p50 dec':>8}{'warm':>6}"
        f"{'resolve/s':>11}{'scan/s':>10}{'×scan':>7}{'lat/ref':>8}"
    )
    print(header)
    print("-" * len(header))
    for name, r in rows:
        print(
            f"{name:<27}{r['agents']:>7.0f}{r['depth']:>6.0f}{r['res']:>6.1f}{r['alive']:>6.0f}"
            f"{r['req_s']:>10.0f}"
            f"{r['p50_us']:>8.1f}{r['p99_us']:>8.1f}{r['started'] * 100:>7.0f}"
            f"{r['p50_start_us']:>7.1f}{r['p50_other_us']:>8.1f}{r['warm_us']:>6.1f}"
            f"{r['resolve']:>11.0f}{r['scan']:>10.0f}"
            f"{r['resolve'] / r['scan']:>7.1f}{r['p50_us'] / ref['p50_us']:>8.2f}"
        )
    target = 50_000
    verdict = "meets" if ref["req_s"] >= target else "MISSES"
    print(f"\nMENTOR-1: {ref['req_s']:.0f} requests/s {verdict} the target of {target}/s.")
    print("res: mean resources a request needs (its agent's subtree); live: actions running")
    print(
        "or pending at the end. start%: requests that started executing; p50 st / p50 dec: median latency of a"
    )
    print("request that starts (decision + command + task) / that is ignored or delayed.")
    print("warm: µs per request when one ignored request is repeated in the busy forest")
    print("(the decision alone, without the mix of first-time actions and task start-ups).")
    print("lat/ref: p50 latency relative to MENTOR-1 (same process); ×scan: indexed policy")
    print("vs. the reference that scans every live action for the conflicting set.")
    ratios = _bench_ratios(600 if args.quick else 3000)
    by_task = _bench_ratios(600 if args.quick else 3000, actuator="task")
    ref_us = ratios["call_soon_us"]
    stock_us = ratios["stock_call_soon_us"]
    print(
        f"\nMENTOR-1 request p50 against a bare loop.call_soon round trip: on the same "
        f"virtual loop ({ref_us:.2f} µs; the target's reference) and on a stock asyncio "
        f"loop ({stock_us:.2f} µs; the virtual loop skips a poll per pass, so its round "
        "trip is cheaper):"
    )
    print(f"{'request':<10}{'p50 µs':>9}{'ratio':>8}{'× stock':>9}{'target':>8}  verdict")
    for kind in ("started", "ignored"):
        us = ratios[f"{kind}_us"]
        ok = "meets" if us / ref_us <= 4.0 else "MISSES"
        print(f"{kind:<10}{us:>9.2f}{us / ref_us:>7.1f}×{us / stock_us:>8.1f}×{'≤ 4×':>8}  {ok}")
    task_ref = by_task["call_soon_us"]
    print(
        "on the simulated robot (the default backend: motions on loop callbacks); with an "
        "actuator whose perform runs in a task (any other backend), same run: started "
        f"{by_task['started_us']:.2f} µs = {by_task['started_us'] / task_ref:.1f}×, ignored "
        f"{by_task['ignored_us']:.2f} µs = {by_task['ignored_us'] / task_ref:.1f}× "
        f"its round trip ({task_ref:.2f} µs)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
