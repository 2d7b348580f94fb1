"""The live view: plain lines off a terminal, an in-place block on one."""

from __future__ import annotations

import io
import os
import re
import shutil

import pytest

from mentorguide.player.live import LiveView
from mentorguide.profile import Profile
from mentorguide.protocols import SpeechEvent

TEXT = "Hello there. Look at this!"


def _feed(view: LiveView) -> None:
    view.on_trace({"t": 0.0, "event": "speech_start", "text": TEXT})
    view.on_speech(SpeechEvent("word", 0.0, offset=0, length=5))
    view.on_trace(
        {
            "t": 0.1,
            "event": "start",
            "action_id": "a1",
            "action": "anim:right_arm;wave;1",
            "source": "scenario",
            "resources": ["right_arm"],
            "agent": "right_arm",
        }
    )
    view.on_trace({"t": 0.6, "event": "progress", "action_id": "a1", "progress": 0.5})
    view.on_speech(SpeechEvent("word", 0.9, offset=13, length=4))


def test_plain_lines_when_not_a_terminal(profile: Profile) -> None:
    out = io.StringIO()
    view = LiveView(profile, stream=out, tty=False)
    _feed(view)
    lines = out.getvalue().splitlines()
    assert lines[0].endswith("“Hello there.”")
    assert "right_arm" in lines[1] and "anim:right_arm;wave;1" in lines[1]
    assert lines[2].endswith("“Look at this!”")
    assert "\x1b[" not in out.getvalue()


def test_frame_shows_the_sentence_and_each_resource(profile: Profile) -> None:
    out = io.StringIO()
    view = LiveView(profile, stream=out, tty=True, color=True, width=100)
    _feed(view)
    frame = view.frame()
    assert "Look" in frame[0] and "\x1b[1mLook\x1b[0m" in frame[0]
    assert len(frame) == 1 + len(profile.resources)
    arm = next(line for line in frame if line.strip().startswith("right_arm"))
    assert "anim:right_arm;wave;1" in arm and "█████" in arm
    view.draw()
    view.on_trace({"t": 2.5, "event": "complete", "action_id": "a1"})
    view.draw()
    # the second draw moves the cursor up over the first block
    assert f"\x1b[{len(frame)}F" in out.getvalue()
    assert "idle" in next(line for line in view.frame() if "right_arm" in line)


class _Closed:
    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self) -> None:
        raise BrokenPipeError(32, "Broken pipe")

    def isatty(self) -> bool:
        return False


class _ClosedCounting(_Closed):
    def __init__(self) -> None:
        self.writes = 0

    def write(self, text: str) -> int:
        self.writes += 1
        return super().write(text)


def test_a_closed_stream_never_breaks_the_run(profile: Profile) -> None:
    for tty in (False, True):
        stream = _ClosedCounting()
        view = LiveView(profile, stream=stream, tty=tty)  # type: ignore[arg-type]
        _feed(view)  # a BrokenPipeError here would fail the test
        view.on_trace({"t": 1.0, "event": "cancel", "action_id": "a1", "agent": "right_arm"})
        view.draw()
        # the view went quiet after the first failed write instead of retrying each event
        assert stream.writes == 1
        # and it still follows the run: the cancelled arm is idle in its frame
        assert "idle" in next(line for line in view.frame() if "right_arm" in line)


def test_an_idle_resource_shows_the_pose_it_holds(profile: Profile) -> None:
    view = LiveView(profile, stream=io.StringIO(), tty=True)
    pose = {
        "event": "start",
        "action_id": "a2",
        "action": "pose:left_arm;thinking",
        "source": "scenario",
        "resources": ["left_arm"],
        "agent": "left_arm",
    }
    view.on_trace({"t": 0.0, **pose})
    view.on_trace({"t": 1.0, "event": "complete", "action_id": "a2"})
    wave = {
        "event": "start",
        "action_id": "a3",
        "action": "anim:right_arm;wave;1",
        "source": "scenario",
        "resources": ["right_arm"],
        "agent": "right_arm",
    }
    view.on_trace({"t": 1.0, **wave})
    view.on_trace({"t": 3.0, "event": "complete", "action_id": "a3"})
    frame = view.frame()
    left = next(line for line in frame if line.strip().startswith("left_arm"))
    right = next(line for line in frame if line.strip().startswith("right_arm"))
    assert "holds pose:left_arm;thinking" in left
    assert "holds" not in right  # an animation does not stay
    view.on_trace({"t": 3.1, **pose, "action_id": "a4"})
    view.on_trace({"t": 3.2, "event": "cancel", "action_id": "a4", "by": "a5"})
    assert "holds" not in next(line for line in view.frame() if line.strip().startswith("left_arm"))


LONG = (
    "Our benchmark is the famous potato chip test: pick up one single chip without "
    "breaking it, then put it back on the plate, gently, in front of everyone here."
)
_SGR = re.compile(r"\x1b\[[0-9;]*m")


def _long_view(profile: Profile, **kwargs: object) -> LiveView:
    view = LiveView(profile, stream=io.StringIO(), tty=True, **kwargs)  # type: ignore[arg-type]
    view.on_trace({"t": 0.0, "event": "speech_start", "text": LONG})
    at = LONG.index("plate")
    view.on_speech(SpeechEvent("word", 3.0, offset=at, length=len("plate")))
    view.on_trace(
        {
            "t": 3.1,
            "event": "start",
            "action_id": "a7",
            "action": "anim:right_arm;count_on_fingers;2",
            "source": "background",
            "resources": ["right_arm"],
        }
    )
    return view


def _shown(line: str) -> str:
    return _SGR.sub("", line)


@pytest.mark.parametrize("width", [40, 60, 80, 100, 160])
def test_every_line_fits_the_width_and_cuts_are_marked(profile: Profile, width: int) -> None:
    """Issue 10: fixed at 100 columns, the sentence wrapped in 60/80 columns and stale
    copies stacked down the screen; the words before the current one vanished."""
    view = _long_view(profile, width=width)
    frame = view.frame()
    assert all(len(_shown(line)) <= width - 1 for line in frame), [
        (len(_shown(x)), _shown(x)) for x in frame
    ]
    sentence = _shown(frame[0])
    assert "plate" in sentence
    if len(LONG) > width:  # the sentence cannot fit: both cuts are marked
        assert "“…" in sentence and "…”" in sentence
        before = sentence.split("plate")[0]
        assert before.rstrip().endswith("the"), "the words just before the current one stay"
    arm = _shown(next(line for line in frame if line.strip().startswith("right_arm")))
    assert "background" in arm and "▕" in arm  # the source and the bar stay in view
    assert "anim:right_arm;count_on_fingers;2" in arm or ("anim:ri" in arm and "…" in arm)


def test_the_width_follows_the_terminal_when_it_is_resized(
    profile: Profile, monkeypatch: pytest.MonkeyPatch
) -> None:
    size = [os.terminal_size((60, 24))]
    monkeypatch.setattr(shutil, "get_terminal_size", lambda fallback=(80, 24): size[0])
    view = _long_view(profile)
    assert max(len(_shown(x)) for x in view.frame()) <= 59
    size[0] = os.terminal_size((120, 24))
    wide = view.frame()
    assert max(len(_shown(x)) for x in wide) > 59 and all(len(_shown(x)) <= 119 for x in wide)
    view.draw()
    size[0] = os.terminal_size((50, 24))
    view.draw()  # the old, wider block is cleared below the cursor before the new one
    assert "F\x1b[J" in view.stream.getvalue()  # type: ignore[attr-defined]


def test_no_color_drops_every_style_code(profile: Profile, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NO_COLOR", "1")
    view = _long_view(profile, width=80)
    frame = view.frame()
    assert not any("\x1b[" in line for line in frame)
    view.draw()
    drawn = view.stream.getvalue()  # type: ignore[attr-defined]
    assert not _SGR.search(drawn) and "\x1b[2K" in drawn  # cursor codes stay
    monkeypatch.setenv("NO_COLOR", "")  # empty: colour stays (no-color.org)
    assert any(_SGR.search(line) for line in _long_view(profile, width=80).frame())
