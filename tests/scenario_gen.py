"""Hypothesis strategy for whole scenario texts: words, punctuation and tags, with
clusters of tags at one word (the same instant, SPEC §4 rule 6) drawn often."""

from __future__ import annotations

from hypothesis import strategies as st

from mentorguide.profile import Profile
from mentorguide.tour import Tour

__all__ = ["scenario_texts", "tag_pool"]

_WORDS = [
    "welcome",
    "here",
    "this",
    "robot",
    "was",
    "built",
    "with",
    "care",
    "and",
    "it",
    "can",
    "walk",
    "look",
    "at",
    "the",
    "arm",
    "every",
    "joint",
    "moves",
    "quickly",
    "so",
    "please",
    "watch",
    "closely",
    "now",
]


def tag_pool(profile: Profile, tour: Tour) -> list[str]:
    """Every valid tag text of ``profile`` with ``tour``'s exhibits (a few each kind)."""
    tags: list[str] = []
    for spec in profile.agents:
        tags += [f"<pose:{spec.name};{p}>" for p in spec.poses]
        tags += [f"<anim:{spec.name};{a};1>" for a in spec.animations]
    for kind in ("facial", "brows", "eyes"):
        if kind in profile.tags:
            tags += [f"<{kind}:{v}>" for v in profile.tags[kind].values]
    tags += ["<look:audience>", "<look:listener>", "<turn:audience>", "<turn:45>"]
    tags += [f"<exh:{e}>" for e in tour.exhibit_ids] * 2
    tags += [f"<look:{e}>" for e in tour.exhibit_ids]
    return tags


def scenario_texts(profile: Profile, tour: Tour, *, max_words: int = 40) -> st.SearchStrategy[str]:
    """Scenario texts: up to ``max_words`` words, each with 0–3 tags before it."""
    pool = tag_pool(profile, tour)
    cluster = st.lists(st.sampled_from(pool), min_size=0, max_size=3).flatmap(
        lambda tags: st.tuples(st.just(tags), st.sampled_from([" ", ", ", " ", ""]))
    )
    word = st.tuples(
        cluster,
        st.sampled_from(_WORDS),
        st.sampled_from(["", "", "", ",", ".", "?", "!"]),
        st.sampled_from([None, None, None, None, None, "<pause:0.5>"]),
    )

    def render(items: list[tuple[tuple[list[str], str], str, str, str | None]]) -> str:
        out: list[str] = []
        for (tags, sep), w, punct, pause in items:
            if tags:
                out.append(sep.join(tags) + " ")
            out.append(w + punct + " ")
            if pause:
                out.append(pause + " ")
        return "".join(out).strip()

    return st.lists(word, min_size=1, max_size=max_words).map(render)
