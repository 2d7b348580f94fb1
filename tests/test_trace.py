"""The trace records events with the SPEC's keys and round-trips through JSONL."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

import mentorguide
from mentorguide.trace import (
    SCHEMA,
    TERMINAL_EVENTS,
    Trace,
    header,
    make_header,
    read_trace,
    timed,
    write_trace,
)


def _header(**extra: object) -> dict[str, object]:
    return make_header(
        profile="MENTOR-1",
        system="multiagent",
        seed=3,
        clock="virtual",
        tour="lab",
        backend="sim",
        **extra,
    )


def test_emit_drops_none_and_uses_clock(tmp_path: Path) -> None:
    now = [1.25]
    trace = Trace(clock=lambda: now[0])
    seen: list[str] = []
    trace.add_sink(lambda e: seen.append(e["event"]))
    trace.emit("request", agent="head", action_id="a1", action="look:listener", reason=None)
    now[0] = 2.0
    trace.emit("complete", agent="head", action_id="a1")
    assert trace.events[0] == {
        "t": 1.25,
        "event": "request",
        "agent": "head",
        "action_id": "a1",
        "action": "look:listener",
    }
    assert seen == ["request", "complete"]
    path = trace.write(tmp_path / "sub" / "trace.jsonl")
    assert read_trace(path) == trace.events
    assert [e["event"] for e in trace.of("complete")] == ["complete"]
    assert {"ignore", "complete", "cancel", "fail"} == TERMINAL_EVENTS


def test_read_trace_names_bad_line(tmp_path: Path) -> None:
    f = tmp_path / "t.jsonl"
    f.write_text('{"t": 0, "event": "speech_start"}\nnot json\n', encoding="utf-8")
    with pytest.raises(ValueError, match=r"t.jsonl:2"):
        read_trace(f)
    f.write_text('{"t": 0}\n', encoding="utf-8")
    with pytest.raises(ValueError, match=r"t.jsonl:1: a trace event needs"):
        read_trace(f)


def test_a_failed_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "trace.jsonl"
    target.mkdir()  # the rename onto a folder fails
    trace = Trace()
    trace.emit("speech_start", t=0.0)
    with pytest.raises(OSError):
        trace.write(target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trace.jsonl"]


def test_an_event_stamped_in_the_past_is_written_at_the_last_time() -> None:
    """Issue 10: 92 of 666 events of a real-time trace were out of time order."""
    now = [2.0]
    trace = Trace(clock=lambda: now[0])
    seen: list[float] = []
    trace.add_sink(lambda e: seen.append(e["t"]))
    trace.emit("start", action_id="a2")
    trace.emit("speech_mark", t=1.5, mark="pause", pause=0.3)  # read the clock earlier
    now[0] = 2.5
    trace.emit("complete", action_id="a2")
    assert [e["t"] for e in trace.events] == [2.0, 2.0, 2.5] == seen
    assert trace.last_t == 2.5


@given(st.lists(st.floats(min_value=-1e6, max_value=1e6), max_size=50))
def test_written_times_never_go_back(times: list[float]) -> None:
    trace = Trace()
    for t in times:
        trace.emit("progress", t=t)
    stamps = [e["t"] for e in trace.events]
    assert stamps == sorted(stamps)
    assert all(s >= round(t, 6) for s, t in zip(stamps, times, strict=True))


def test_header_has_the_spec_keys_and_no_time() -> None:
    assert _header() == {
        "event": "header",
        "schema": SCHEMA,
        "mentorguide": mentorguide.__version__,
        "profile": "MENTOR-1",
        "system": "multiagent",
        "seed": 3,
        "clock": "virtual",
        "tour": "lab",
        "backend": "sim",
    }
    assert SCHEMA == 2
    assert _header(stops=["a", "b"])["stops"] == ["a", "b"]  # a tour's own keys
    with pytest.raises(ValueError, match="schema"):
        _header(schema=1)  # the SPEC's keys are not the caller's to override


def test_header_is_the_first_record_everywhere(tmp_path: Path) -> None:
    """In ``events``, in the file, in every sink's stream; never in ``of()`` or ``timed()``."""
    early: list[str] = []
    trace = Trace(lambda: 1.0)
    trace.add_sink(lambda e: early.append(e["event"]))
    trace.set_header(_header())
    late: list[str] = []
    trace.add_sink(lambda e: late.append(e["event"]))
    trace.emit("speech_start")
    trace.emit("done")
    assert trace.header == _header() and trace.events[0] == _header()
    assert early == late == ["header", "speech_start", "done"]
    assert [e["event"] for e in trace.of("speech_start", "done")] == ["speech_start", "done"]
    assert [e["event"] for e in timed(trace.events)] == ["speech_start", "done"]
    path = trace.write(tmp_path / "t.jsonl")
    assert path.read_text(encoding="utf-8").splitlines()[0].startswith('{"event": "header"')
    back = read_trace(path)
    assert back == trace.events and header(back) == _header()
    trace.set_header(_header(extra=1))  # replaced, not added
    assert [e["event"] for e in trace.events].count("header") == 1
    assert header(timed(back)) is None and header([]) is None


def test_a_header_after_the_first_line_is_refused(tmp_path: Path) -> None:
    path = write_trace([{"t": 0.0, "event": "speech_start"}, _header()], tmp_path / "t.jsonl")
    with pytest.raises(ValueError, match=r"t.jsonl:2: the header must be the trace.s first line"):
        read_trace(path)
    with pytest.raises(ValueError, match="make_header"):
        Trace().set_header({"t": 0.0, "event": "header"})


@pytest.mark.parametrize("digits", [3, 6])
def test_round6_and_round3_round_as_round_bit_for_bit(digits: int) -> None:
    import math
    import random
    import struct

    from mentorguide.trace import round3, round6

    fast = {3: round3, 6: round6}[digits]
    rng = random.Random(6)
    values = [0.0, -0.0, 5e-7, -5e-7, 1e-7, 4.9999995e5, 5e5, 1e12, math.inf, -math.inf, 3, True]
    for _ in range(20000):
        values.append(rng.randint(-(2**36), 2**46) * 2.0**-30)  # virtual-loop times
        values.append((rng.randint(-(10**9), 10**11) + 0.5) / 1e6)  # near a half
        values.append(math.nextafter(values[-1], rng.choice([0.0, 1e300])))
        values.append(rng.uniform(-1e6, 1e6))
        values.append((rng.randint(0, 2000) + 0.5) / 1e3)  # a progress fraction near a half
        values.append(rng.random())
    for t in values:
        got, expected = fast(t), round(t, digits)
        assert type(got) is type(expected), t
        assert struct.pack("d", got) == struct.pack("d", expected), t
