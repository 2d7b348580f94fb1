"""Property tests: the parser never raises, never loses spoken text, and round-trips."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mentorguide.language import format_number, parse
from mentorguide.language.actions import (
    Action,
    Anim,
    Brows,
    Eyes,
    Facial,
    Look,
    Pause,
    Pose,
    Turn,
)
from mentorguide.language.repair import LOOKALIKES, strip_bidi
from mentorguide.profile import Profile, load_profile

_PROFILE: Profile = load_profile("mentor1")

_tagish = st.text(alphabet="<>:;*_@(){}\\ tfacilpose", max_size=30)
_cyrillic = st.text(alphabet=st.characters(min_codepoint=0x400, max_codepoint=0x4FF), max_size=20)
# look-alike tag characters and bidirectional controls (SPEC §2)
_lookalike = st.text(
    alphabet="‹›＜＞：；ｆａｃｉｌｊｏｙ\u3000\u202a\u202e\u2066\u2069<>:;joy", max_size=20
)
_anything = (
    st.text(max_size=200)
    | st.builds(
        lambda parts: "".join(parts),
        st.lists(_cyrillic | _tagish | _lookalike | st.text(max_size=10), max_size=12),
    )
    | st.builds(lambda a, b, c: a + b + c, st.text(max_size=40), _tagish, st.text(max_size=40))
)


def _strip_spans(source: str, spans: tuple[tuple[int, int], ...]) -> str:
    out, prev = [], 0
    for start, end in spans:
        assert prev <= start < end <= len(source)
        out.append(source[prev:start])
        prev = end
    out.append(source[prev:])
    return "".join(out)


@settings(max_examples=400, deadline=None)
@given(_anything, st.booleans())
def test_never_raises_and_text_is_source_minus_tag_spans(text: str, with_profile: bool) -> None:
    s = parse(text, _PROFILE if with_profile else None)
    # spoken: the source minus tag spans, minus bidirectional controls (never spoken)
    assert s.text == strip_bidi(_strip_spans(text, s.spans))[0]
    for start, _ in s.spans:
        window = strip_bidi(text[start:])[0][:13]
        # a span is a tag (its '<' may be a look-alike), maybe in a wrapper
        assert any(c == "<" or LOOKALIKES.get(c) == "<" for c in window)
    for tag in s.tags:
        assert 0 <= tag.offset <= len(s.text)
    assert [t.index for t in s.tags] == list(range(len(s.tags)))
    assert len(s.tags) <= len(s.spans)


_prose = st.text(
    alphabet=st.characters(
        # tag syntax, and the look-alikes of '<' (they would open a look-alike tag)
        blacklist_characters="<>*`\\{}@_(" + "".join(c for c, a in LOOKALIKES.items() if a == "<"),
        blacklist_categories=("Cs",),
    ),
    max_size=30,
) | st.sampled_from(["Привет, друзья! ", "Смотрите: ", "ёжик — это ", " 3D", "\n"])

_raw_tags = st.sampled_from(
    [
        "<facial:joy>",
        "**<facial:sad>**",
        "<anim:head;noding;2>",
        "<FACIAL:JOY>",
        "<dance:x>",
        "(*@\\textbf{<pose:head\\_and\\_arms;proud>}@*)",
        "<pause:-1>",
        "< eyes : warm >",
        "<facial:excited>",
    ]
)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_prose, _raw_tags), max_size=8), _prose)
def test_spoken_characters_are_kept_verbatim(parts: list[tuple[str, str]], tail: str) -> None:
    source = "".join(p + t for p, t in parts) + tail
    s = parse(source, _PROFILE)
    # every spoken character kept verbatim, except bidirectional controls (removed, warned)
    assert s.text == strip_bidi("".join(p for p, _ in parts) + tail)[0]
    assert len(s.spans) == len(parts)


def _canonical_actions() -> st.SearchStrategy[Action]:
    p = _PROFILE
    arms = list(p.pose_agents)
    pose = st.sampled_from(arms).flatmap(
        lambda a: st.sampled_from(p.agent_map[a].poses).map(lambda n: Pose(agent=a, name=n))
    )
    anim = st.sampled_from([a for a in arms if p.agent_map[a].animations]).flatmap(
        lambda a: st.builds(
            lambda n, k: Anim(agent=a, name=n, times=k),
            st.sampled_from(list(p.agent_map[a].animations)),
            st.integers(1, 10),
        )
    )
    values = lambda t: st.sampled_from(p.tags[t].values)  # noqa: E731
    # the whole of each SPEC §2 range, bounds included
    coord = st.decimals(min_value=-100, max_value=100, places=2).map(float)
    angle = st.decimals(min_value=-360, max_value=360, places=2).map(float)
    return st.one_of(
        pose,
        anim,
        values("facial").map(lambda v: Facial(emotion=v)),
        values("brows").map(lambda v: Brows(position=v)),
        values("eyes").map(lambda v: Eyes(tint=v)),
        st.sampled_from(["audience", "listener", "soft_gripper"]).map(lambda v: Look(target=v)),
        st.tuples(coord, coord, coord).map(lambda xyz: Look(target=",".join(_fmt(v) for v in xyz))),
        angle.map(lambda v: Turn(target=_fmt(v))),
        st.decimals(min_value="0.1", max_value=30, places=1).map(lambda v: Pause(seconds=float(v))),
    )


def _fmt(v: float) -> str:
    return format_number(v)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(_prose, _canonical_actions()), max_size=8), _prose)
def test_round_trip_for_canonical_scenarios(parts: list[tuple[str, Action]], tail: str) -> None:
    source = "".join(p + a.render() for p, a in parts) + tail
    s = parse(source, _PROFILE)
    assert s.diagnostics == ()
    assert [t.action for t in s.tags] == [a for _, a in parts]
    assert s.render() == source


_WORDS = ["facial", "anim", "pose", "look", "exh", "pause", "head", "right_arm", "joy"]
_WORDS += ["nodding", "audience", "soft_gripper", "1e400", "nan", "Ж", "\r"]
_pieces = st.sampled_from([*"<>:;*_@(){}\\ `,.-0123456789\n", *_WORDS])


@settings(max_examples=300, deadline=None)
@given(st.lists(_pieces, max_size=40).map("".join), st.booleans())
def test_render_is_a_fixed_point(text: str, with_profile: bool) -> None:
    profile = _PROFILE if with_profile else None
    once = parse(text, profile).render()
    again = parse(once, profile)
    assert again.render() == once
    assert not again.has_errors
