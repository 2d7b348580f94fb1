"""espeak-ng through ctypes: real speech with sample-accurate mark times (SPEC §9).

The PyPI wrappers only shell out to the ``espeak-ng`` program and give no timing, so
this module talks to ``libespeak-ng.so.1`` directly. An utterance becomes SSML with a
``<mark name=…/>`` in the white space before each tag's word (never inside a word, which
would split it) and a ``<break>`` for each pause. espeak-ng synthesises it in
SYNCHRONOUS mode (about 1000× faster than real time) on one worker thread, because the
engine is process-global; its callback hands over PCM and events, and every mark's and
word's time is ``sample / rate`` of *that same run*, whose audio is then played. So the
cue times and the sound cannot drift apart.

Playback streams the PCM to ``aplay -t raw -f S16_LE -r 22050 -c 1 -``, or writes it to
a WAV file. With no audio device (aplay and espeak exit 0 even then, so the device is
checked, not the return code) or in virtual time the events are still reported on the
clock, silently, and the engine says so once through ``notice``.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import logging
import shutil
import threading
import wave
from array import array
from bisect import bisect_left, bisect_right
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from mentorguide.errors import SpeechError, SpeechUnavailable
from mentorguide.language.ssml import escape
from mentorguide.player.speech.plan import (
    SpeechPlan,
    anchor_word,
    mark_insert_position,
    split_words,
)
from mentorguide.player.speech.timing_model import LANGUAGE_RATES, replay_plan
from mentorguide.protocols import Clock, SpeechEvent, SpeechListener, Utterance

__all__ = [
    "INSTALL_HINT",
    "EspeakEngine",
    "Synthesis",
    "audio_device_problem",
    "build_ssml",
    "espeak_available",
    "pcm_silences",
]

INSTALL_HINT = "sudo apt-get install espeak-ng libespeak-ng1  (Debian/Ubuntu)"
_LIBRARY = "libespeak-ng.so.1"
_log = logging.getLogger("mentorguide.speech")

# espeak_lib.h constants
_AUDIO_OUTPUT_SYNCHRONOUS = 2
_INITIALIZE_DONT_EXIT = 0x8000
_CHARS_UTF8 = 0x01
_SSML = 0x10
_POS_CHARACTER = 1
_PARAM_RATE = 1
_EV_LIST_TERMINATED = 0
_EV_WORD = 1
_EV_MARK = 3

VOICES: dict[str, str] = {"en": "en-us", "ru": "ru"}
"""espeak-ng voice for each language code; other languages use the code itself."""


class _EventId(ctypes.Union):
    _fields_ = (
        ("number", ctypes.c_int),
        ("name", ctypes.c_char_p),
        ("string", ctypes.c_char * 8),
    )


class _Event(ctypes.Structure):
    _fields_ = (
        ("type", ctypes.c_int),
        ("unique_identifier", ctypes.c_uint),
        ("text_position", ctypes.c_int),
        ("length", ctypes.c_int),
        ("audio_position", ctypes.c_int),
        ("sample", ctypes.c_int),
        ("user_data", ctypes.c_void_p),
        ("id", _EventId),
    )


_Callback = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event)
)


@dataclass(frozen=True, slots=True)
class _RawEvent:
    kind: int
    text_position: int
    length: int
    sample: int
    name: str | None


@dataclass(frozen=True, slots=True)
class Synthesis:
    """One espeak-ng run: 16-bit mono PCM at ``rate`` and the plan timed from it."""

    pcm: bytes
    rate: int
    plan: SpeechPlan
    ssml: str


class _Library:
    """The process-global espeak-ng engine, used only from its one worker thread."""

    def __init__(self) -> None:
        self.executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="espeak-ng")
        self._lib: ctypes.CDLL | None = None
        self._callback: object = None
        self.rate = 0
        self._chunks: list[bytes] = []
        self._events: list[_RawEvent] = []
        self._abort = threading.Event()
        self._voice: str | None = None
        self._wpm: int | None = None

    # --- called in the worker thread only
    def _ensure(self) -> ctypes.CDLL:
        if self._lib is not None:
            return self._lib
        try:
            lib = ctypes.CDLL(_LIBRARY)
        except OSError as exc:
            raise SpeechUnavailable(
                f"espeak-ng: cannot load {_LIBRARY} ({exc}); install it with: {INSTALL_HINT}, "
                "or use the timing model (--speech model)"
            ) from exc
        lib.espeak_Initialize.restype = ctypes.c_int
        lib.espeak_Initialize.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int)
        lib.espeak_SetVoiceByName.argtypes = (ctypes.c_char_p,)
        lib.espeak_SetParameter.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.c_int)
        lib.espeak_Synth.argtypes = (
            ctypes.c_char_p,
            ctypes.c_size_t,
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.c_uint,
            ctypes.c_uint,
            ctypes.c_void_p,
            ctypes.c_void_p,
        )
        rate = lib.espeak_Initialize(_AUDIO_OUTPUT_SYNCHRONOUS, 0, None, _INITIALIZE_DONT_EXIT)
        if rate <= 0:
            raise SpeechUnavailable(
                f"espeak-ng: espeak_Initialize failed (returned {rate}): the voice data "
                f"(espeak-ng-data) is probably missing; install it with: {INSTALL_HINT}"
            )
        self._callback = _Callback(self._on_synth)
        lib.espeak_SetSynthCallback(self._callback)
        self.rate = rate
        self._lib = lib
        return lib

    def _on_synth(
        self, wav: ctypes._Pointer[ctypes.c_short], count: int, events: ctypes._Pointer[_Event]
    ) -> int:
        if count > 0 and wav:
            self._chunks.append(ctypes.string_at(wav, count * 2))
        i = 0
        while True:
            ev = events[i]
            if ev.type == _EV_LIST_TERMINATED:
                break
            if ev.type in (_EV_WORD, _EV_MARK):
                name = None
                if ev.type == _EV_MARK and ev.id.name:
                    name = ev.id.name.decode("utf-8", "replace")
                self._events.append(
                    _RawEvent(ev.type, ev.text_position, ev.length, ev.sample, name)
                )
            i += 1
        return 1 if self._abort.is_set() else 0

    def synthesize(self, ssml: str, voice: str, wpm: int) -> tuple[bytes, list[_RawEvent], int]:
        lib = self._ensure()
        if voice != self._voice:
            if lib.espeak_SetVoiceByName(voice.encode()) != 0:
                raise SpeechError(
                    f"espeak-ng: no voice '{voice}'; list the installed ones with "
                    "`espeak-ng --voices` and pass one as voice=..."
                )
            self._voice = voice
            self._wpm = None
        if wpm != self._wpm:
            lib.espeak_SetParameter(_PARAM_RATE, wpm, 0)
            self._wpm = wpm
        self._chunks, self._events = [], []
        self._abort.clear()
        data = ssml.encode("utf-8")
        status = lib.espeak_Synth(
            data, len(data) + 1, 0, _POS_CHARACTER, 0, _CHARS_UTF8 | _SSML, None, None
        )
        if status != 0 and not self._abort.is_set():
            raise SpeechError(f"espeak-ng: espeak_Synth failed with status {status}")
        return b"".join(self._chunks), list(self._events), self.rate

    # --- called from any thread
    def abort(self) -> None:
        self._abort.set()


_library: _Library | None = None
_library_lock = threading.Lock()


def _get_library() -> _Library:
    global _library
    with _library_lock:
        if _library is None:
            _library = _Library()
        return _library


def espeak_available() -> bool:
    """True when ``libespeak-ng.so.1`` can be loaded (no synthesis is done)."""
    try:
        ctypes.CDLL(_LIBRARY)
    except OSError:
        return False
    return True


def build_ssml(utterance: Utterance) -> tuple[str, list[int]]:
    """SSML for an utterance and, for each text character, its 0-based position in it.

    Marks go to the white space before their word (SPEC §9), pauses become ``<break>``
    at their offset (a pause and a mark at one place: the pause first), text is
    XML-escaped. The space before a mark that follows a full stop becomes a newline
    (same length, same speech), because espeak-ng drops a mark after ``. ``.
    """
    text = utterance.text
    words = split_words(text)
    inserts: dict[int, list[str]] = {}
    for offset, seconds in sorted(utterance.pauses):
        at = min(max(0, offset), len(text))
        at = min(at, mark_insert_position(text, words, at))  # never inside a word
        inserts.setdefault(at, []).append(f'<break time="{round(max(0.0, seconds) * 1000)}ms"/>')
    newlines: set[int] = set()
    for mark in utterance.marks:
        at = mark_insert_position(text, words, mark.offset)
        name = escape(mark.name).replace('"', "&quot;")
        inserts.setdefault(at, []).append(f'<mark name="{name}"/>')
        if _after_full_stop(text, at):
            newlines.add(at - 1)
    parts = ["<speak>"]
    length = len(parts[0])
    positions: list[int] = []
    for i, ch in enumerate(text):
        for piece in inserts.get(i, ()):
            parts.append(piece)
            length += len(piece)
        positions.append(length)
        piece = "\n" if i in newlines else escape(ch)
        parts.append(piece)
        length += len(piece)
    for piece in inserts.get(len(text), ()):
        parts.append(piece)
    parts.append("</speak>")
    return "".join(parts), positions


def _after_full_stop(text: str, at: int) -> bool:
    """Whether the white space just before ``at`` follows a full stop (``word. |``)."""
    if at == 0 or not text[at - 1].isspace():
        return False
    i = at - 1
    while i > 0 and not text[i - 1].isalnum():
        i -= 1
        if text[i] == ".":
            return True
    return False


def _plan_from_run(
    utterance: Utterance, positions: list[int], raw: list[_RawEvent], samples: int, rate: int
) -> SpeechPlan:
    """Turn espeak-ng events into a plan: times are ``sample / rate``, word offsets map
    back from SSML positions (1-based characters) to the utterance text. A mark espeak-ng
    did not report is timed by its anchor word's onset."""
    by_name = {m.name: m for m in utterance.marks}
    events: list[SpeechEvent] = []
    last_word_start = -1
    for ev in raw:
        t = ev.sample / rate
        if ev.kind == _EV_MARK:
            mark = by_name.get(ev.name or "")
            if mark is not None:
                events.append(SpeechEvent("mark", t, name=mark.name, offset=mark.offset))
            continue
        if ev.length <= 0:
            continue  # espeak reports punctuation as zero-length words
        start = max(0, bisect_right(positions, ev.text_position - 1) - 1)
        end = max(start + 1, bisect_right(positions, ev.text_position - 1 + ev.length - 1))
        if start <= last_word_start:
            continue  # a number spoken as several words repeats its position
        last_word_start = start
        events.append(SpeechEvent("word", t, offset=start, length=end - start))
    reported = {e.name for e in events if e.kind == "mark"}
    missing = [m for m in utterance.marks if m.name not in reported]
    if missing:
        words = split_words(utterance.text)
        onsets = sorted((e.offset or 0, e.t) for e in events if e.kind == "word")
        for mark in missing:
            k = anchor_word(words, mark.offset)
            at = samples / rate
            if k is not None:
                i = bisect_left(onsets, (words[k].start, -1.0))
                if i < len(onsets):
                    at = onsets[i][1]
            events.append(SpeechEvent("mark", at, name=mark.name, offset=mark.offset))
    rank = {"mark": 0, "word": 1}
    events.sort(key=lambda e: (e.t, rank.get(e.kind, 2)))  # a mark stays before its word
    return SpeechPlan(utterance, samples / rate, tuple(events))


SILENCE_LEVEL = 328
"""Peak amplitude (of 32767, i.e. 1 %) below which 10 ms of audio count as silent."""
SILENCE_MIN = 0.15
"""Seconds of continuous silence that make a pause (shorter gaps are articulation)."""
_WINDOW_S = 0.01


def pcm_silences(
    pcm: bytes, rate: int, *, level: int = SILENCE_LEVEL, minimum: float = SILENCE_MIN
) -> tuple[tuple[float, float], ...]:
    """The pauses of 16-bit mono PCM: (start, seconds) of each run of 10 ms windows whose
    peak stays below ``level`` for at least ``minimum`` seconds (lead-in, punctuation,
    ``<break>`` and trailing silence alike), from the very audio that is played."""
    samples = array("h")
    samples.frombytes(pcm[: len(pcm) // 2 * 2])
    window = max(1, round(rate * _WINDOW_S))
    n = len(samples)
    out: list[tuple[float, float]] = []
    quiet_from: int | None = None
    for i in range(0, n, window):
        chunk = samples[i : i + window]
        if max(chunk) < level and min(chunk) > -level:
            if quiet_from is None:
                quiet_from = i
            continue
        if quiet_from is not None and (i - quiet_from) >= minimum * rate:
            out.append((round(quiet_from / rate, 6), round((i - quiet_from) / rate, 6)))
        quiet_from = None
    if quiet_from is not None and (n - quiet_from) >= minimum * rate:
        out.append((round(quiet_from / rate, 6), round((n - quiet_from) / rate, 6)))
    return tuple(out)


def audio_device_problem() -> str | None:
    """Why PCM cannot be played here (``None`` = it can). aplay exits 0 even with no
    device, so this looks for the player and for a sound card."""
    if shutil.which("aplay") is None:
        return "aplay not found (install alsa-utils)"
    cards = Path("/proc/asound/cards")
    try:
        listing = cards.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return "no sound card (/proc/asound/cards is missing)"
    if not listing.strip() or "no soundcards" in listing:
        return "no sound card (/proc/asound/cards lists none)"
    return None


Sink = Literal["auto", "aplay", "none"]


class EspeakEngine:
    """Speaks through espeak-ng; implements :class:`~mentorguide.protocols.SpeechEngine`.

    ``voice`` overrides the voice chosen by the utterance's language (``en`` → ``en-us``,
    ``ru`` → ``ru``); ``wpm`` overrides the rate, which by default is the timing model's
    rate for the language so both engines speak at about the same pace. ``sink``:
    ``auto`` plays through aplay when a device is there, ``aplay`` insists, ``none`` is
    silent. ``wav`` writes each utterance's audio to that file instead of playing it.
    ``notice`` receives one-line messages for a person (default: the log).
    ``words=False`` reports only start, marks and end while speaking.
    """

    def __init__(
        self,
        clock: Clock,
        *,
        voice: str | None = None,
        wpm: int | None = None,
        sink: Sink = "auto",
        wav: str | Path | None = None,
        notice: Callable[[str], None] | None = None,
        words: bool = True,
    ) -> None:
        self.clock = clock
        self.words = words
        self.voice = voice
        self.wpm = wpm
        self.sink: Sink = sink
        self.wav = Path(wav) if wav is not None else None
        self._notice = notice or _log.warning
        self._noticed: set[str] = set()
        self._prepared: tuple[Utterance, Synthesis] | None = None
        self.last_synthesis: Synthesis | None = None

    def _say_once(self, message: str) -> None:
        if message not in self._noticed:
            self._noticed.add(message)
            self._notice(message)

    def _voice_for(self, language: str) -> str:
        if self.voice is not None:
            return self.voice
        base = language.split("-")[0].split("_")[0].lower()
        return VOICES.get(base, base)

    def _wpm_for(self, language: str) -> int:
        if self.wpm is not None:
            return self.wpm
        base = language.split("-")[0].split("_")[0].lower()
        rate = LANGUAGE_RATES.get(base, LANGUAGE_RATES["en"])
        return round(rate.wpm)

    async def synthesize(self, utterance: Utterance) -> Synthesis:
        """Synthesise on the worker thread: audio plus the plan timed from its samples."""
        library = _get_library()
        ssml, positions = build_ssml(utterance)
        voice, wpm = self._voice_for(utterance.language), self._wpm_for(utterance.language)
        if getattr(self.clock, "is_virtual", False):
            # A virtual loop jumps to its next timer while it waits for a thread, so a
            # synthesis would seem to take seconds (a resume re-plans mid-run): block the
            # loop for the few milliseconds instead, and virtual time stands still.
            pcm, raw, rate = library.executor.submit(library.synthesize, ssml, voice, wpm).result()
        else:
            loop = asyncio.get_running_loop()
            future = loop.run_in_executor(library.executor, library.synthesize, ssml, voice, wpm)
            try:
                pcm, raw, rate = await future
            except asyncio.CancelledError:
                library.abort()
                raise
        plan = _plan_from_run(utterance, positions, raw, len(pcm) // 2, rate)
        plan = replace(plan, pauses=pcm_silences(pcm, rate))
        synthesis = Synthesis(pcm=pcm, rate=rate, plan=plan, ssml=ssml)
        self.last_synthesis = synthesis
        if self.wav is not None:
            _write_wav(self.wav, synthesis)
        return synthesis

    async def prepare(self, utterance: Utterance) -> SpeechPlan:
        """Synthesise now; :meth:`speak` of the same utterance plays this very run."""
        synthesis = await self.synthesize(utterance)
        self._prepared = (utterance, synthesis)
        return synthesis.plan

    async def speak(self, utterance: Utterance, listener: SpeechListener) -> None:
        """Play the utterance and report its events at ``sample / rate`` on the clock."""
        if self._prepared is not None and self._prepared[0] == utterance:
            synthesis = self._prepared[1]
        else:
            synthesis = await self.synthesize(utterance)
        self._prepared = None
        player = await self._open_sink(synthesis)
        try:
            await replay_plan(self.clock, synthesis.plan, listener, words=self.words)
            if player is not None:
                with contextlib.suppress(TimeoutError):
                    async with asyncio.timeout(2.0):
                        await player.wait()
        finally:
            if player is not None and player.returncode is None:
                player.kill()
                with contextlib.suppress(ProcessLookupError, TimeoutError):
                    async with asyncio.timeout(1.0):
                        await player.wait()

    def check_output(self) -> bool:
        """Whether audio will be played; says once why not (call it early, e.g. before a
        live view takes the terminal). Needs the running loop (virtual or real)."""
        if self.wav is not None:
            self._say_once(f"espeak-ng: audio written to {self.wav}; speech is timed by the clock")
            return False
        if getattr(self.clock, "is_virtual", False):
            self._say_once(
                "espeak-ng: virtual time, so audio is not played; marks keep espeak's times"
            )
            return False
        if self.sink == "none":
            return False
        problem = audio_device_problem()
        if problem is not None:
            if self.sink == "aplay":
                raise SpeechError(f"espeak-ng: cannot play audio: {problem}")
            self._say_once(
                f"espeak-ng: no audio device ({problem}); speaking silently, timed by the clock"
            )
            return False
        return True

    async def _open_sink(self, synthesis: Synthesis) -> asyncio.subprocess.Process | None:
        """Start aplay streaming the PCM, or explain why speech is silent."""
        if not self.check_output():
            return None
        process = await asyncio.create_subprocess_exec(
            "aplay",
            "-q",
            "-t",
            "raw",
            "-f",
            "S16_LE",
            "-r",
            str(synthesis.rate),
            "-c",
            "1",
            "-",
            stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.DEVNULL,
            stderr=asyncio.subprocess.DEVNULL,
        )
        assert process.stdin is not None
        stdin = process.stdin

        async def feed() -> None:
            with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                stdin.write(synthesis.pcm)
                await stdin.drain()
                stdin.close()

        task = asyncio.get_running_loop().create_task(feed())
        self._feeder = task  # keep a reference until it finishes
        return process


def _write_wav(path: Path, synthesis: Synthesis) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with wave.open(str(path), "wb") as fh:
        fh.setnchannels(1)
        fh.setsampwidth(2)
        fh.setframerate(synthesis.rate)
        fh.writeframes(synthesis.pcm)
