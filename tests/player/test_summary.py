"""Counting a trace for the closing summary."""

from __future__ import annotations

import pytest

from mentorguide.player.summary import summarize
from mentorguide.profile import Profile
from mentorguide.tour import Corpus


def test_counts_outcomes_by_source() -> None:
    events = [
        {"t": 1.0, "event": "speech_start"},
        {"t": 1.5, "event": "request", "action_id": "a1", "source": "scenario", "planned_t": 1.5},
        {"t": 1.5, "event": "start", "action_id": "a1", "source": "scenario"},
        {"t": 2.0, "event": "request", "action_id": "a2", "source": "scenario", "planned_t": 2.0},
        {
            "t": 2.0,
            "event": "ignore",
            "action_id": "a2",
            "source": "scenario",
            "rule": "higher_priority_holds",
        },
        {"t": 2.5, "event": "request", "action_id": "a3", "source": "scenario", "planned_t": 2.5},
        {"t": 2.5, "event": "delay", "action_id": "a3", "source": "scenario"},
        {"t": 2.6, "event": "cancel", "action_id": "a1", "source": "scenario", "by": "a4"},
        {"t": 2.7, "event": "start", "action_id": "a3", "source": "scenario"},
        {"t": 3.0, "event": "start", "action_id": "d1", "source": "default"},
        {"t": 4.0, "event": "start", "action_id": "s1", "source": "stop"},
        {"t": 5.0, "event": "done"},
    ]
    s = summarize(events)
    assert (s.tags, s.started, s.ignored, s.delayed, s.interrupted) == (3, 4, 1, 1, 1)
    assert (s.defaults, s.safe_moves, s.from_tags) == (1, 1, 2)
    assert s.duration == 4.0
    assert s.ignore_reasons == {"higher_priority_holds": 1}
    assert s.cue_latency_max is not None and abs(s.cue_latency_max - 0.2) < 1e-9
    text = "\n".join(s.lines())
    assert "interrupted" in text and "higher_priority_holds 1" in text


def test_an_empty_trace_counts_nothing() -> None:
    s = summarize([])
    assert s.duration == 0.0 and s.started == 0 and s.cue_latency_mean is None


@pytest.mark.parametrize("system", ["multiagent", "baseline"])
def test_the_summary_counts_actions_as_the_metrics_do(
    system: str, profile: Profile, corpus: Corpus
) -> None:
    """Issue 10: the demo said 62 actions where `metrics` on its trace said 59 (the
    summary counted a composite's parts and pauses as actions of their own)."""
    from mentorguide.experiment.metrics import compute_metrics
    from mentorguide.player import run

    for item in corpus.exhibits:
        text = item.scenario if system == "multiagent" else item.baseline
        assert text is not None
        events = run(text, profile=profile, tour=corpus.tour, system=system, seed=1).events
        s, m = summarize(events), compute_metrics(events, profile)
        assert (s.started, s.interrupted, s.ignored, s.delayed, s.tags) == (
            m.total_actions,
            m.interrupted,
            m.ignored,
            m.delayed,
            m.tags,
        ), item.id
