"""Lint an LLM-written scenario: repairs, dropped tags, spoken text and SSML marks.

An LLM's tagged narrative often arrives with markdown or LaTeX around its tags, a
misspelt gesture, a body part instead of an agent name or an emotion the robot does
not have. ``parse`` with the MENTOR-1 profile and the tour repairs what it safely can
(each repair a warning saying what the tag became), drops the rest with an error, and
gives the spoken text, the typed tags with their offsets, and SSML for the speech engine.
"""

from __future__ import annotations

from mentorguide.language import parse
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus

SCENARIO = (
    "**<facial:joy>** Hello, young engineers! <exh:quadruped_robto> Meet Pixel, "
    "our four-legged robot. <anim:right_hand;wave> It weighs twelve kilograms, "
    "(*@\\textbf{<pose:head\\_and\\_arms;proud>}@*) and <anim:head;noding;2> it can trot. "
    "<facial:excited> Twelve motors! <pause:0.5> <look:listener> Want to see it?"
)


def main() -> None:
    profile = load_profile("mentor1")
    tour = load_corpus(bundled_corpus_path()).tour
    scenario = parse(SCENARIO, profile, tour)

    print("diagnostics:")
    for d in scenario.diagnostics:
        print(" ", d.format("scenario.txt"))
    print(f"\n{len(scenario.tags)} valid tags, errors: {scenario.has_errors}")
    for tag in scenario.tags:
        word = scenario.text[tag.offset :].split(maxsplit=1)
        print(
            f"  t{tag.index} {tag.canonical:<32} fires at offset {tag.offset:3} ({word[0] if word else '<end>'!r})"
        )
    print("\nspoken text:\n ", scenario.text)
    print("\ncanonical scenario:\n ", scenario.render())
    print("\nSSML:\n ", scenario.to_ssml())


if __name__ == "__main__":
    main()
