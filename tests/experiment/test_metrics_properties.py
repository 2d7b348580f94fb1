"""Property tests: metrics on random traces agree with a brute-force time-sampling reference."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.experiment.metrics import compute_metrics, idle_channels
from mentorguide.profile import Profile, load_profile
from mentorguide.trace import TraceEvent

from .tracebuild import TraceBuilder

PROFILE = load_profile("mentor1")
_ACTIONS = [
    ("anim:right_arm;wave;1", "scenario"),
    ("pose:left_arm;raised", "scenario"),
    ("pose:both_arms;neutral", "scenario"),
    ("facial:joy", "scenario"),
    ("eyes:warm", "scenario"),
    ("look:listener", "default"),
    ("turn:audience", "scenario"),
    ("anim:left_arm;scratch_myself;1", "background"),
    ("pose:right_arm;neutral", "stop"),
]
_STEP = 0.01  # every time below is a multiple of 0.1, so sampling mid-step never hits a bound


def _tenths(lo: int, hi: int) -> st.SearchStrategy[int]:
    """A time in tenths of a second, as an integer: sums stay exact (6.1 + 1.8 in floats is
    7.8999999999999995, and a boundary that moves by 1e-15 flips a sample)."""
    return st.integers(lo, hi)


@st.composite
def traces(
    draw: st.DrawFn,
) -> tuple[list[TraceEvent], list[tuple[float, float, tuple[str, ...]]], list[tuple[float, float]]]:
    b = TraceBuilder()
    speech_end = draw(_tenths(10, 100))
    b.ev(0.0, "speech_start")
    b.ev(speech_end / 10, "speech_end")
    done = speech_end + draw(_tenths(0, 30))
    pauses: list[tuple[float, float]] = []
    for _ in range(draw(st.integers(0, 4))):
        t = draw(_tenths(0, speech_end))
        length = draw(_tenths(1, 15))
        b.ev(t / 10, "speech_mark", mark="pause", pause=length / 10)
        pauses.append((t / 10, (t + length) / 10))
    actions: list[tuple[float, float, tuple[str, ...]]] = []
    for _ in range(draw(st.integers(0, 12))):
        action, source = draw(st.sampled_from(_ACTIONS))
        t0 = draw(_tenths(0, done))
        t1 = min(done, t0 + draw(_tenths(0, 40)))
        end = draw(st.sampled_from(["complete", "cancel", "fail"]))
        aid = b.run(
            t0 / 10, t1 / 10, action, source=source, end=end, by="x" if end == "cancel" else None
        )
        res = tuple(next(e for e in b.events if e.get("action_id") == aid)["resources"])
        actions.append((t0 / 10, t1 / 10, res))
    b.ev(done / 10, "done")
    return b.sorted(), actions, pauses


def _reference(
    events: list[TraceEvent],
    actions: list[tuple[float, float, tuple[str, ...]]],
    pauses: list[tuple[float, float]],
    profile: Profile,
) -> tuple[dict[str, float], float]:
    done = next(e["t"] for e in events if e["event"] == "done")
    end = next(e["t"] for e in events if e["event"] == "speech_end")
    n = round(done / _STEP)
    chans = idle_channels(profile)
    busy = dict.fromkeys(chans, 0)
    silent = 0
    for i in range(n):
        t = (i + 0.5) * _STEP
        running = [res for a, b, res in actions if a <= t < b]
        for name, res in chans.items():
            if any(set(res) & set(r) for r in running):
                busy[name] += 1
        speaking = t < end and not any(a <= t < b for a, b in pauses)
        if running and not speaking:
            silent += 1
    idle = {k: 100.0 * (1 - v / n) if n else 100.0 for k, v in busy.items()}
    return idle, silent * _STEP


@settings(max_examples=150, deadline=None)
@given(traces())
def test_idle_and_silent_time_match_sampling(
    case: tuple[
        list[TraceEvent], list[tuple[float, float, tuple[str, ...]]], list[tuple[float, float]]
    ],
) -> None:
    events, actions, pauses = case
    m = compute_metrics(events, PROFILE)
    idle, silent = _reference(events, actions, pauses, PROFILE)
    for name, pct in idle.items():
        assert abs(m.idle(name) - pct) < 1e-6, name
    assert abs(m.silent_animation_s - silent) < 1e-6
    assert 0.0 <= m.silent_animation_s <= m.duration_s + 1e-9
    assert m.total_actions == len(actions)
    assert m.interrupted <= m.total_actions
    assert m.body_default + m.body_nondefault + m.emotion_default + m.emotion_nondefault == len(
        actions
    )
