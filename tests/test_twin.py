"""The slots twins (mentorguide._twin): what they build is what the constructor builds."""

from __future__ import annotations

import dataclasses
import pickle
from typing import Any

import pytest

from mentorguide._twin import slots_twin
from mentorguide.control.commands import _CommandTwin
from mentorguide.language import parse
from mentorguide.player.speech.plan import (
    Word,
    _EventTwin,
    _speech_event,
    _WordTwin,
    split_words,
)
from mentorguide.player.timeline import Cue, _CueTwin
from mentorguide.profile import load_profile
from mentorguide.protocols import Command, SpeechEvent

_MADE: list[tuple[type, Any]] = [
    (_WordTwin, Word(3, 9, "robots")),
    (_EventTwin, SpeechEvent("mark", 1.25, "m3", 40, None)),
    (
        _CueTwin,
        Cue(parse("Hi <facial:joy> there.", load_profile("mentor1")).tags[0], "m1", 2.5, 0.1),
    ),
    (
        _CommandTwin,
        Command("a1", "head", "look", None, 1, (1.0, 2.0, 0.5), None, 0.6, ("head",), "p2"),
    ),
]


@pytest.mark.parametrize(("twin", "made"), _MADE, ids=lambda x: type(x).__name__)
def test_a_twin_filled_and_retyped_is_the_constructors_object(twin: type, made: Any) -> None:
    built = twin()
    for f in dataclasses.fields(made):
        setattr(built, f.name, getattr(made, f.name))
    built.__class__ = type(made)
    assert type(built) is type(made)
    assert built == made and hash(built) == hash(made) and repr(built) == repr(made)
    assert pickle.loads(pickle.dumps(built)) == made
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.__setattr__(dataclasses.fields(made)[0].name, None)


def test_the_builders_make_what_the_constructors_make() -> None:
    text = "Meet Pixel, our four-legged robot: 12 kg!"
    assert split_words(text) == tuple(
        Word(*span, text[span[0] : span[1]])
        for span in ((0, 4), (5, 10), (12, 15), (16, 27), (28, 33), (35, 37), (38, 40))
    )
    for args in (("word", 0.5, None, 3, 4), ("mark", 2.0, "m1", 10, None), ("end", 9.0)):
        assert _speech_event(*args) == SpeechEvent(*args)  # type: ignore[arg-type]


def test_only_slots_dataclasses_without_post_init_get_a_twin() -> None:
    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        x: int

    @dataclasses.dataclass(frozen=True, slots=True)
    class Derived:
        x: int

        def __post_init__(self) -> None:
            pass

    for cls in (NoSlots, Derived):
        with pytest.raises(TypeError, match="slots_twin"):
            slots_twin(cls)
