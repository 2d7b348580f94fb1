"""Property tests: random request streams, checked on the trace (invariants I1–I8).

Streams run in virtual time on the simulated robot, on the MENTOR-1 forest with the
corpus tour and on random forests built with ``profile_from_dict``. Every trace must
pass :func:`~mentorguide.control.check_trace` (I1–I7), the robot must never see two
commands on one resource at once (I1, from the body's side), limbs end in their safe
pose after stop (I6), and the same stream with the same seed gives the same trace (I8).
"""

from __future__ import annotations

from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mentorguide.backends.sim import Fault, SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.language import parse_action
from mentorguide.profile import Profile, load_profile, profile_from_dict
from mentorguide.tour import Tour, bundled_corpus_path, load_tour
from mentorguide.trace import Trace

MENTOR1 = load_profile("mentor1")
TOUR = load_tour(bundled_corpus_path() / "tour.toml")
MENTOR1_EXAMPLES = 500
RANDOM_FOREST_EXAMPLES = 400
FAULT_EXAMPLES = 150


def _pool(profile: Profile, tour: Tour) -> list[str]:
    tags: list[str] = []
    for spec in profile.agents:
        tags += [f"pose:{spec.name};{p}" for p in spec.poses]
        tags += [f"anim:{spec.name};{a};1" for a in spec.animations]
    for kind in ("facial", "brows", "eyes"):
        if kind in profile.tags:
            tags += [f"{kind}:{v}" for v in profile.tags[kind].values]
    if "look" in profile.tags:
        tags += ["look:audience", "look:listener", "look:1,2,1.5"]
        tags += [f"look:{e}" for e in tour.exhibit_ids]
    if "turn" in profile.tags:
        tags += ["turn:audience", "turn:45", "turn:-120"]
        tags += [f"turn:{e}" for e in tour.exhibit_ids]
    if "exh" in profile.tags:
        tags += [f"exh:{e}" for e in tour.exhibit_ids] * 3
    return tags


_step = st.tuples(
    st.integers(min_value=0, max_value=60).map(lambda n: n / 20),  # 0..3 s
    st.integers(min_value=0, max_value=10_000),  # which action
    st.sampled_from([None, None, None, None, 0, 1, 3, 5]),  # override priority
)


def _play(
    profile: Profile,
    tour: Tour,
    steps: list[tuple[float, int, int | None]],
    *,
    seed: int,
    ending: str,
    faults: tuple[Fault, ...] = (),
) -> tuple[list[dict[str, Any]], SimRobot]:
    pool = [parse_action(t, profile) for t in _pool(profile, tour)]
    robot = SimRobot(profile, faults=faults)

    async def body() -> list[dict[str, Any]]:
        clock = LoopClock()
        clock.start()
        trace = Trace()
        d = Dispatcher(profile, robot, clock=clock, trace=trace, tour=tour, seed=seed)
        d.activate()
        for dt, which, priority in steps:
            await clock.sleep(dt)
            d.request(pool[which % len(pool)], priority=priority)
        if ending == "settle":
            await d.settle()
            await clock.sleep(30.0)  # let defaults and background play
            await d.stop()
        elif ending == "preempt":
            await d.preempt()
        else:
            await d.stop()
        d.request(pool[len(steps) % len(pool)])  # I7: a stopped forest starts nothing
        await clock.sleep(5.0)
        return trace.events

    events: list[dict[str, Any]] = VirtualClock().run(body)
    return events, robot


def _assert_sound(profile: Profile, events: list[dict[str, Any]], robot: SimRobot) -> None:
    assert check_trace(events, profile) == []
    assert robot.overlaps == []
    for spec in profile.agents:
        if spec.safe_pose is not None:
            assert robot.state.poses.get(spec.name) == spec.safe_pose


@settings(
    max_examples=MENTOR1_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    steps=st.lists(_step, min_size=1, max_size=40),
    seed=st.integers(0, 3),
    ending=st.sampled_from(["settle", "stop", "preempt"]),
)
def test_mentor1_streams_keep_every_invariant(
    steps: list[tuple[float, int, int | None]], seed: int, ending: str
) -> None:
    events, robot = _play(MENTOR1, TOUR, steps, seed=seed, ending=ending)
    _assert_sound(MENTOR1, events, robot)
    again, _ = _play(MENTOR1, TOUR, steps, seed=seed, ending=ending)
    assert again == events  # I8: determinism


@settings(max_examples=FAULT_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    steps=st.lists(_step, min_size=1, max_size=20),
    kind=st.sampled_from(["fail", "hang", "slow"]),
    match=st.sampled_from(["right_arm", "head", "carriage", "emotion", "anim", "point"]),
)
def test_faulty_actuators_never_break_the_invariants(
    steps: list[tuple[float, int, int | None]], kind: str, match: str
) -> None:
    fault = Fault(kind, match=match, at=0.5, times=2)  # type: ignore[arg-type]
    events, robot = _play(MENTOR1, TOUR, steps, seed=0, ending="settle", faults=(fault,))
    assert check_trace(events, MENTOR1) == []
    assert robot.overlaps == []


@st.composite
def _forest(draw: st.DrawFn) -> Profile:
    """A random forest of 1..14 agents, depth ≤ 6; every leaf owns one resource."""
    n = draw(st.integers(min_value=1, max_value=14))
    parents: list[int | None] = [None]
    depth = [0]
    for i in range(1, n):
        p = draw(st.one_of(st.none(), st.integers(min_value=0, max_value=i - 1)))
        if p is not None and depth[p] >= 5:
            p = None
        parents.append(p)
        depth.append(0 if p is None else depth[p] + 1)
    has_children = {p for p in parents if p is not None}
    agents: list[dict[str, Any]] = []
    for i in range(n):
        name = f"ag{i}"
        agent: dict[str, Any] = {
            "name": name,
            "poses": ["neutral", "up"],
            "animations": {"g": draw(st.sampled_from([0.5, 1.0, 2.0, 3.0]))},
        }
        if parents[i] is not None:
            agent["parent"] = f"ag{parents[i]}"
        if i not in has_children:
            agent["resources"] = [f"r{i}"]
            agent["safe_pose"] = "neutral"
        if draw(st.booleans()):
            agent["default"] = f"pose:{name};neutral"
            agent["default_delay"] = draw(st.sampled_from([0.5, 2.0, 5.0]))
            if draw(st.booleans()):
                agent["background"] = [f"anim:{name};g;1", f"pose:{name};up"]
                agent["background_delay"] = draw(st.sampled_from([1.0, 4.0]))
        agents.append(agent)
    data = {
        "robot": {"name": "random"},
        "tags": {"pose": {"priority": 2, "duration": 1.0}, "anim": {"priority": 3}},
        "agent": agents,
    }
    return profile_from_dict(data, source="<random forest>")


@settings(
    max_examples=RANDOM_FOREST_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    profile=_forest(),
    steps=st.lists(_step, min_size=1, max_size=25),
    ending=st.sampled_from(["settle", "stop", "preempt"]),
)
def test_random_forests_keep_every_invariant(
    profile: Profile, steps: list[tuple[float, int, int | None]], ending: str
) -> None:
    tour = Tour()
    events, robot = _play(profile, tour, steps, seed=1, ending=ending)
    _assert_sound(profile, events, robot)
    again, _ = _play(profile, tour, steps, seed=1, ending=ending)
    assert again == events


_REPLAY = """
import random
from tests.control.test_properties import MENTOR1, TOUR, _play
rng = random.Random(11)
steps = [(rng.randint(0, 60) / 20, rng.randint(0, 10_000), rng.choice([None, None, 5])) for _ in range(60)]
events, robot = _play(MENTOR1, TOUR, steps, seed=2, ending="settle")
print(events)
print([(e.command.action_id, e.command.target, e.command.angle_deg) for e in robot.log])
"""


def test_trace_does_not_depend_on_string_hashing() -> None:
    """I8 across processes: set and dict orders must not leak into decisions."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    outputs = []
    for hash_seed in ("1", "2", "3"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        done = subprocess.run(
            [sys.executable, "-c", _REPLAY],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 0, done.stderr
        outputs.append(done.stdout)
    assert outputs[0] == outputs[1] == outputs[2]
    assert "delegate" in outputs[0] or "delay" in outputs[0]
