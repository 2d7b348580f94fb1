"""Simulate before playing: which gestures a run would lose, before the robot moves.

``simulate`` plays a scenario in virtual time with the code ``mentorguide play --fast``
runs (same robot profile, tour, seed and system), so its predictions are exact: every
tag that would be ignored (by what, which rule), delayed (for what, how long) or
interrupted (by what, at what progress, at which word). Here the wave comes while the
arm still shows the space, and on the baseline the exhibit pointing is cut short.
"""

from __future__ import annotations

from mentorguide import load_profile, simulate
from mentorguide.tour import bundled_corpus_path, load_corpus

SCENARIO = (
    "<anim:right_arm;show_space;1> Welcome to our laboratory! <anim:right_arm;wave;1> "
    "Hello, everyone. <pose:right_arm;raised> <anim:right_arm;beckon;1> Come closer, "
    "<exh:mentor1_robot> this is MENTOR-1. <turn:audience> It talks with its hands. "
    "<facial:joy> Have fun!"
)


def main() -> None:
    profile = load_profile("mentor1")
    tour = load_corpus(bundled_corpus_path()).tour
    for system in ("multiagent", "baseline"):
        sim = simulate(SCENARIO, profile=profile, tour=tour, system=system, seed=0)
        print(f"{system}: {sim.duration:.1f} s simulated, {sim.summary()}")
        for p in sim.predictions:
            print(f"  1:{p.col}: {p.outcome}: {p.message()}")


if __name__ == "__main__":
    main()
