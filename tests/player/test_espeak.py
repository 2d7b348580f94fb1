"""espeak-ng for real: marks in order, inside the audio, on the right words, en and ru."""

from __future__ import annotations

import wave
from pathlib import Path

import pytest

from mentorguide.clock import RealClock, VirtualClock
from mentorguide.errors import SpeechUnavailable
from mentorguide.language import parse
from mentorguide.player.speech import EspeakEngine, SpeechPlan, build_ssml, espeak_available
from mentorguide.player.speech import espeak as espeak_module
from mentorguide.player.speech.plan import anchor_word, split_words
from mentorguide.profile import Profile
from mentorguide.protocols import SpeechEvent, SpeechMark, Utterance
from mentorguide.tour import Corpus

needs_espeak = pytest.mark.skipif(
    not espeak_available(),
    reason="libespeak-ng.so.1 is not installed (apt-get install libespeak-ng1)",
)
pytestmark = [pytest.mark.espeak, needs_espeak]


def _prepare(utterance: Utterance) -> SpeechPlan:
    clock = VirtualClock()
    return clock.run(EspeakEngine(clock).prepare(utterance))


def _check_marks(plan: SpeechPlan) -> None:
    """Every mark reported once, in time order, inside the audio, and the first word
    spoken from the mark on is the mark's own word (so it never fell inside another)."""
    u = plan.utterance
    words = split_words(u.text)
    marks = plan.marks
    assert [m.name for m in sorted(marks, key=lambda m: m.t)] == [m.name for m in marks]
    assert sorted(str(m.name) for m in marks) == sorted(m.name for m in u.marks)
    times = [m.t for m in marks]
    assert times == sorted(times)
    spoken = plan.words
    for mark in marks:
        assert 0.0 <= mark.t <= plan.duration
        k = anchor_word(words, mark.offset or 0)
        if k is None:
            continue
        # the first word espeak speaks at or after the mark is the mark's word
        after = [w for w in spoken if w.t >= mark.t - 1e-9]
        assert after, f"no word after mark {mark.name}"
        assert after[0].offset == words[k].start, (mark, after[0], words[k])


def test_english_marks_are_on_their_words() -> None:
    text = 'Hello, dear friends. This is MENTOR-1 speaking. Look "here" now! And there.'
    marks = tuple(
        SpeechMark(f"t{i}", text.index(w))
        for i, w in enumerate(["dear", "This", "MENTOR", '"here', "And"])
    )
    plan = _prepare(Utterance(text, "en", marks, ((text.index("And"), 0.5),)))
    _check_marks(plan)
    assert len(plan.marks) == 5


def test_russian_marks_are_on_their_words() -> None:
    text = "Перед вами экзоскелет. Он весит двадцать три килограмма, и крепится ремнями."
    marks = tuple(
        SpeechMark(f"t{i}", text.index(w))
        for i, w in enumerate(["вами", "Он", "двадцать", "крепится"])
    )
    plan = _prepare(Utterance(text, "ru", marks))
    _check_marks(plan)
    # text positions are characters, not UTF-8 bytes: words map back onto the text
    assert [text[(w.offset or 0) : (w.offset or 0) + (w.length or 0)] for w in plan.words][:3] == [
        "Перед",
        "вами",
        "экзоскелет",
    ]


@pytest.mark.parametrize("exhibit", ["mentor1_robot", "exoskeleton"])
def test_corpus_scenario_marks(exhibit: str, corpus: Corpus, profile: Profile) -> None:
    entry = corpus.get(exhibit)
    assert entry.scenario is not None
    scenario = parse(entry.scenario, profile, corpus.tour)
    plan = _prepare(scenario.utterance(entry.exhibit.language))
    _check_marks(plan)


def test_ssml_escapes_text_and_keeps_marks_out_of_words() -> None:
    text = 'Fish & chips <cheap> "now"'
    u = Utterance(
        text, "en", (SpeechMark("a", text.index("hips")), SpeechMark("b", text.index("now")))
    )
    ssml, positions = build_ssml(u)
    assert "&amp;" in ssml and "&lt;cheap&gt;" in ssml
    assert ssml.index('<mark name="a"/>') < ssml.index("chips")
    assert ssml.index('<mark name="b"/>') < ssml.index('"now"')
    assert len(positions) == len(text)


def test_speak_without_an_audio_device_is_clock_timed_and_says_so(tmp_path: Path) -> None:
    clock = RealClock()
    notices: list[str] = []
    engine = EspeakEngine(clock, notice=notices.append, sink="auto")
    events: list[tuple[SpeechEvent, float]] = []
    u = Utterance("Hi there.", "en", (SpeechMark("m", 3),))

    async def main() -> None:
        await engine.speak(u, lambda e: events.append((e, clock.now())))

    if espeak_module.audio_device_problem() is None:
        pytest.skip("this machine has an audio device")
    clock.run(main())
    assert any("no audio device" in n for n in notices)
    kinds = [e.kind for e, _ in events]
    assert kinds[0] == "start" and kinds[-1] == "end" and "mark" in kinds
    start, end = events[0][1], events[-1][1]
    assert engine.last_synthesis is not None
    # Timed by the clock: never shorter than the plan; later only by the loop's latency
    # (on a loaded machine a real-time run ends up to a few tenths of a second late).
    duration = engine.last_synthesis.plan.duration
    assert duration - 0.05 <= end - start <= duration + 0.5


def test_wav_output(tmp_path: Path) -> None:
    clock = VirtualClock()
    target = tmp_path / "out.wav"
    engine = EspeakEngine(clock, wav=target, notice=lambda _: None)
    plan = clock.run(engine.prepare(Utterance("Hello world.", "en")))
    with wave.open(str(target)) as fh:
        assert fh.getframerate() == 22050 and fh.getnchannels() == 1
        assert fh.getnframes() / fh.getframerate() == pytest.approx(plan.duration)


def test_missing_library_is_reported_with_the_install_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(espeak_module, "_LIBRARY", "libespeak-ng-missing.so.9")
    monkeypatch.setattr(espeak_module, "_library", None)
    clock = VirtualClock()
    with pytest.raises(SpeechUnavailable, match="apt-get install espeak-ng"):
        clock.run(EspeakEngine(clock).prepare(Utterance("x", "en")))
    monkeypatch.setattr(espeak_module, "_library", None)


def test_cancel_stops_speech_at_once() -> None:
    clock = RealClock()
    engine = EspeakEngine(clock, sink="none")
    events: list[SpeechEvent] = []
    text = "This sentence is long enough to be cut off well before it ends, surely."
    u = Utterance(text, "en", (SpeechMark("late", text.index("surely")),))

    async def main() -> float:
        import asyncio

        await engine.prepare(u)
        task = asyncio.create_task(engine.speak(u, events.append))
        await asyncio.sleep(0.4)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task
        cut = clock.now()
        await asyncio.sleep(0.3)
        return cut

    cut = clock.run(main())
    assert events and events[0].kind == "start"
    assert all(e.t <= cut for e in events)
    assert not any(e.kind in ("end", "mark") for e in events)


def test_empty_utterance() -> None:
    plan = _prepare(Utterance("", "en"))
    assert plan.marks == () and plan.duration >= 0.0


def test_audio_is_streamed_to_aplay(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """With a device, the PCM of the very run that timed the marks goes to aplay's stdin."""
    captured = tmp_path / "pcm.raw"
    fake = tmp_path / "aplay"
    fake.write_text(f'#!/bin/sh\necho "$@" > {tmp_path}/args\ncat > {captured}\n', encoding="utf-8")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}:{__import__('os').environ['PATH']}")
    monkeypatch.setattr(espeak_module, "audio_device_problem", lambda: None)
    clock = RealClock()
    engine = EspeakEngine(clock, notice=lambda _: None)
    u = Utterance("Hi.", "en")
    clock.run(engine.speak(u, lambda e: None))
    assert engine.last_synthesis is not None
    assert captured.read_bytes() == engine.last_synthesis.pcm
    assert (tmp_path / "args").read_text().split() == [
        "-q",
        "-t",
        "raw",
        "-f",
        "S16_LE",
        "-r",
        "22050",
        "-c",
        "1",
        "-",
    ]


def test_player_cues_follow_espeak_marks(profile: Profile, corpus: Corpus) -> None:
    from mentorguide.backends.sim import SimRobot
    from mentorguide.clock import LoopClock
    from mentorguide.control import Dispatcher, check_trace
    from mentorguide.player import Player
    from mentorguide.trace import Trace

    entry = corpus.get("exoskeleton")
    assert entry.scenario is not None
    scenario = parse(entry.scenario, profile, corpus.tour)
    clock = VirtualClock()

    async def main() -> tuple[Trace, SpeechPlan]:
        c = LoopClock()
        trace = Trace(c.now)
        engine = EspeakEngine(c, notice=lambda _: None)
        d = Dispatcher(profile, SimRobot(profile), clock=c, trace=trace, tour=corpus.tour)
        await Player(d, engine, clock=c, trace=trace).play(scenario, language="ru")
        assert engine.last_synthesis is not None
        return trace, engine.last_synthesis.plan

    trace, plan = clock.run(main())
    times = plan.mark_times()
    requests = [e for e in trace.events if e["event"] == "request" and "offset" in e]
    tags = [t for t in scenario.tags if t.action.type != "pause"]
    assert len(requests) == len(tags)
    for request, tag in zip(requests, tags, strict=True):
        assert (
            request["t"] == request["planned_t"] == pytest.approx(times[f"t{tag.index}"], abs=1e-6)
        )
    assert check_trace(trace.events, profile) == []


def test_pauses_come_from_the_audio_and_follow_the_text() -> None:
    u = Utterance(
        "Hello there, my friends. I am a robot.", marks=(), pauses=((25, 0.8),), language="en"
    )
    plan = _prepare(u)
    assert plan.pauses is not None and len(plan.pauses) >= 2
    assert all(t >= 0 and t + s <= plan.duration + 1e-6 for t, s in plan.pauses)
    longest = max(plan.pauses, key=lambda p: p[1])
    assert longest[1] == pytest.approx(0.8, abs=0.15)  # the <break> (with the full stop)
    onsets = [w.t for w in plan.words]
    for t, s in plan.pauses:  # no word starts inside a silence
        assert not any(t + 0.02 < o < t + s - 0.02 for o in onsets)


def test_pcm_silences_finds_runs_of_quiet_windows() -> None:
    from array import array

    from mentorguide.player.speech.espeak import pcm_silences

    rate = 1000
    loud, quiet = [3000, -3000] * 50, [10] * 300
    pcm = array("h", loud + quiet + loud + [0] * 100 + loud + quiet).tobytes()
    assert pcm_silences(pcm, rate) == ((0.1, 0.3), (0.7, 0.3))  # 0.1 s gap is too short
