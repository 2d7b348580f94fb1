"""The grammar and its transformer; the scanner's shortcut agrees with the grammar."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from mentorguide.language.actions import Facial
from mentorguide.language.grammar_reader import TagTransformer, grammar
from mentorguide.language.parser import _PLAIN
from mentorguide.language.transform import RawTag, build_model


def _raw(text: str) -> RawTag:
    transformer: TagTransformer[RawTag] = TagTransformer(lambda raw: raw)
    return transformer.transform(grammar().parse(text))


def test_grammar_reads_type_and_trimmed_params() -> None:
    assert _raw("<anim:head;nodding;2>") == RawTag("anim", ("head", "nodding", "2"))
    assert _raw("< Anim : head ;  noding ; 2 >") == RawTag("Anim", ("head", "noding", "2"))
    assert _raw("<look:1, 2, 3>") == RawTag("look", ("1, 2, 3",))
    assert _raw("<facial:>") == RawTag("facial", ("",))
    assert _raw("<facial>") == RawTag("facial", ())


def test_build_model_reports_instead_of_raising() -> None:
    assert build_model("facial", {"emotion": "joy"}) == Facial(emotion="joy")
    problem = build_model("anim", {"agent": "head", "name": "nodding", "times": 0})
    assert isinstance(problem, str) and "times" in problem
    assert isinstance(build_model("pause", {"seconds": -1.0}), str)


_name = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,8}", fullmatch=True)
_value = st.text(
    alphabet=st.characters(
        blacklist_characters=";<>\\", blacklist_categories=("Cs", "Zs", "Cc", "Zl", "Zp")
    ),
    min_size=1,
    max_size=8,
).filter(lambda v: not any(c.isspace() for c in v))


@given(_name, st.lists(_value, min_size=1, max_size=4))
def test_shortcut_matches_the_grammar(type_: str, params: list[str]) -> None:
    body = f"{type_}:{';'.join(params)}"
    assert _PLAIN.fullmatch(body)
    assert _raw(f"<{body}>") == RawTag(type_, tuple(params))
