"""Repair helpers: wrappers, LaTeX escapes, edit distance and near-miss lookup."""

from __future__ import annotations

from mentorguide.language.repair import (
    find_wrapper,
    nearest,
    normalize_name,
    osa_distance,
    unescape_latex,
)


def test_osa_distance() -> None:
    assert osa_distance("nodding", "nodding") == 0
    assert osa_distance("noding", "nodding") == 1
    assert osa_distance("nodidng", "nodding") == 1  # a swap is one edit
    assert osa_distance("kitten", "sitting") == 3
    assert osa_distance("a", "abcdefgh", limit=2) == 3  # capped at limit + 1


def test_nearest_prefers_synonyms_then_unique_near_misses() -> None:
    agents = ("right_arm", "left_arm", "both_arms", "head")
    synonyms = {"right_hand": "right_arm", "both_hands": "both_arms"}
    assert nearest("right_hand", agents, synonyms) == ("right_arm", "synonym")
    assert nearest("both_hnads", agents, synonyms) == ("both_arms", "synonym")
    assert nearest("rigth_arm", agents, synonyms) == ("right_arm", "near-miss")
    assert nearest("heda", agents) == ("head", "near-miss")
    assert nearest("tail", agents) is None
    assert nearest("sld", ("sad", "sly")) is None  # a tie is not guessed


def test_short_names_allow_one_edit_only() -> None:
    assert nearest("jay", ("joy",)) == ("joy", "near-miss")
    assert nearest("jaa", ("joy",)) is None


def test_find_wrapper_takes_the_widest_pair() -> None:
    src = "x (*@\\textbf{<facial:joy>}@*) y"
    start = src.index("<")
    end = src.index(">") + 1
    o, e, what = find_wrapper(src, start, end, 0)  # type: ignore[misc]
    assert src[o:e] == "(*@\\textbf{<facial:joy>}@*)" and "LaTeX" in what
    src = "**<facial:joy>** and *<eyes:warm>*"
    assert find_wrapper(src, 2, 14, 0)[:2] == (0, 16)  # type: ignore[index]
    assert find_wrapper(src, 22, 33, 16)[:2] == (21, 34)  # type: ignore[index]


def test_find_wrapper_needs_both_sides_and_respects_the_floor() -> None:
    src = "**<facial:joy> text"
    assert find_wrapper(src, 2, 14, 0) is None
    src = "<a:b>**<facial:joy>**"
    assert find_wrapper(src, 7, 19, 7) is None  # may not reach into the previous tag


def test_unescape_latex_and_normalize_name() -> None:
    assert unescape_latex("head\\_and\\_arms") == "head_and_arms"
    assert unescape_latex("50\\% \\& more") == "50% & more"
    assert normalize_name(" Head - Shake ") == "head_shake"
    assert normalize_name("on  heart") == "on_heart"
