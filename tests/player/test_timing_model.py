"""The timing model: rates, pauses, marks on their words, replay on both clocks."""

from __future__ import annotations

import itertools

import pytest

from mentorguide.clock import RealClock, VirtualClock
from mentorguide.player.speech import TimingModel
from mentorguide.protocols import SpeechEvent, SpeechMark, Utterance


def _plan(text: str, language: str = "en", **kw: object) -> list[SpeechEvent]:
    model = TimingModel(VirtualClock())
    return list(model.plan(Utterance(text, language, **kw)).events)  # type: ignore[arg-type]


def test_plan_is_deterministic_and_ordered() -> None:
    u = Utterance("Hello there, friends. Welcome!", "en", (SpeechMark("t0", 6),))
    model = TimingModel(VirtualClock())
    a, b = model.plan(u), model.plan(u)
    assert a == b
    times = [e.t for e in a.events]
    assert times == sorted(times)
    assert a.duration > times[-1]


def test_punctuation_pauses() -> None:
    model = TimingModel(VirtualClock())
    plain = model.plan(Utterance("alpha beta", "en"))
    comma = model.plan(Utterance("alpha, beta", "en"))
    stop = model.plan(Utterance("alpha. beta", "en"))
    dash = model.plan(Utterance("alpha — beta", "en"))
    assert comma.duration - plain.duration == pytest.approx(0.2)
    assert stop.duration - plain.duration == pytest.approx(0.4)
    assert dash.duration - plain.duration == pytest.approx(0.2)


def test_written_pause_adds_exactly_its_seconds_before_the_next_word() -> None:
    model = TimingModel(VirtualClock())
    text = "alpha beta"
    without = model.plan(Utterance(text, "en"))
    with_pause = model.plan(Utterance(text, "en", pauses=((6, 0.8),)))
    assert with_pause.duration - without.duration == pytest.approx(0.8)
    assert with_pause.words[1].t - without.words[1].t == pytest.approx(0.8)
    assert with_pause.words[0].t == without.words[0].t


def test_longer_words_take_longer_and_russian_is_slower() -> None:
    model = TimingModel(VirtualClock())
    short = model.plan(Utterance("cat", "en")).duration
    long = model.plan(Utterance("laboratory", "en")).duration
    assert long > 2 * short
    en = model.plan(Utterance("robot " * 20, "en")).duration
    ru = model.plan(Utterance("робот " * 20, "ru")).duration
    assert ru / en == pytest.approx(155 / 127 * 1.5 / 2.5 * 2 / 2, rel=0.05)


def test_average_rate_matches_the_language_rate() -> None:
    model = TimingModel(VirtualClock())
    # 1.5 syllables per word on average (the English mean): one word per 60/155 s
    text = " ".join(["robot", "cat"] * 50)  # 2 and 1 syllables
    plan = model.plan(Utterance(text, "en"))
    assert len(plan.words) / plan.duration * 60 == pytest.approx(155, rel=0.02)


def test_mark_fires_at_its_anchor_word_onset() -> None:
    text = "one two, three. four"
    marks = (SpeechMark("a", 4), SpeechMark("b", 5), SpeechMark("c", 15), SpeechMark("z", 99))
    model = TimingModel(VirtualClock())
    plan = model.plan(Utterance(text, "en", marks=marks, pauses=((15, 0.5),)))
    onsets = {e.offset: e.t for e in plan.words}
    times = plan.mark_times()
    assert times["a"] == onsets[4] == times["b"]  # inside "two" still fires at its onset
    assert times["c"] == onsets[16]  # after the written pause, on "four"
    assert times["z"] == plan.duration
    kinds = [(e.kind, e.offset) for e in plan.events if e.t == onsets[4]]
    assert kinds[0][0] == "mark"  # a mark comes before its word


def test_speak_reports_events_at_planned_times_in_virtual_time() -> None:
    clock = VirtualClock()
    model = TimingModel(clock)
    u = Utterance("Hello dear friends. Welcome!", "en", (SpeechMark("t0", 6),))
    seen: list[tuple[str, float, float]] = []

    async def main() -> None:
        clock.start()
        await clock.sleep(1.0)
        await model.speak(u, lambda e: seen.append((e.kind, e.t, clock.now())))

    clock.run(main())
    plan = model.plan(u)
    assert [k for k, _, _ in seen] == ["start", *[e.kind for e in plan.events], "end"]
    for (_, t, now), planned in zip(seen[1:-1], plan.events, strict=True):
        assert t == pytest.approx(1.0 + planned.t)
        assert now == pytest.approx(t, abs=1e-9)
    assert seen[-1][1] == pytest.approx(1.0 + plan.duration)


def test_speak_works_in_real_time() -> None:
    clock = RealClock()
    model = TimingModel(clock, speed=40.0)
    seen: list[tuple[float, float]] = []
    u = Utterance("one two three four five", "en", (SpeechMark("m", 8),))

    async def main() -> None:
        await model.speak(u, lambda e: seen.append((e.t, clock.now())))

    clock.run(main())
    assert len(seen) == 2 + 5 + 1
    for planned, actual in seen:
        assert 0 <= actual - planned < 0.05


def test_rejects_a_non_positive_speed() -> None:
    with pytest.raises(ValueError, match="speed"):
        TimingModel(VirtualClock(), speed=0)


def test_empty_utterance_starts_and_ends_at_once() -> None:
    clock = VirtualClock()
    seen: list[SpeechEvent] = []
    u = Utterance("", "en", (SpeechMark("m", 0),))
    clock.run(TimingModel(clock).speak(u, seen.append))
    assert [e.kind for e in seen] == ["start", "mark", "end"]
    assert seen[0].t == seen[-1].t


def test_words_can_be_left_out_of_speech() -> None:
    clock = VirtualClock()
    seen: list[SpeechEvent] = []
    u = Utterance("one two three", "en", (SpeechMark("m", 4),))
    model = TimingModel(clock, words=False)
    clock.run(model.speak(u, seen.append))
    assert [e.kind for e in seen] == ["start", "mark", "end"]
    assert seen[1].t == model.plan(u).mark_times()["m"]


def test_the_ascii_shortcuts_count_as_the_regular_expressions() -> None:
    """An ASCII word's vowel groups by bytes methods, the words by one split: the same
    as the regular expressions they stand in for (random texts, both alphabets)."""
    import random
    import re

    from mentorguide.player.speech import timing_model as tm
    from mentorguide.player.speech.plan import _WORD

    gap_word = re.compile(rf"(\W*)({_WORD.pattern})")
    rng = random.Random(7)
    alphabet = "aeyKbT1_-'’.,: \n!?…é Жо9\u212a"
    for _ in range(3000):
        text = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 24)))
        parts = iter((tm._SPLIT_ASCII if text.isascii() else tm._SPLIT_WORDS).split(text))
        assert list(zip(parts, parts, strict=False)) == gap_word.findall(text)
        for word in _WORD.findall(text):
            lower = word.lower()
            groups = len(tm._VOWEL_GROUP.findall(lower))
            if groups > 1 and lower[-1] == "e" and lower[-2] != "l":
                groups -= 1
            expected = max(groups + 1.2 * len(re.findall(r"\d", lower)), 1.0)
            assert tm._syllables(word, "en") == expected


@pytest.mark.parametrize(("speed", "min_word"), [(1.0, 0.3), (2.0, 0.4), (0.5, 0.6)])
def test_a_plan_gives_each_word_what_word_duration_gives(speed: float, min_word: float) -> None:
    """The plan works a word's time out inline: the same float as word_duration, the
    floor ``min_word`` included (short words at a high floor)."""
    from mentorguide.player.speech.plan import split_words

    model = TimingModel(VirtualClock(), speed=speed, min_word=min_word)
    text = "a I extraordinary be 12 laboratory the"
    words = model.plan(Utterance(text, "en")).words
    starts = [e.t for e in words] + [model.plan(Utterance(text, "en")).duration]
    expected = [model.word_duration(w, "en") for w in split_words(text)]
    assert [b - a for a, b in itertools.pairwise(starts)] == pytest.approx(expected, rel=1e-12)
    assert min_word / speed in expected  # the floor is met by the short words,
    assert max(expected) > min_word / speed  # not by the long ones
