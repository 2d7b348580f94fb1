"""Draw one scenario run as a timeline picture (self-contained HTML/SVG).

Plays a short scenario on the multi-agent system (simulated robot, virtual time), then
draws its trace: the speech row with the words and the tag marks, one row per body
resource with a bar per action coloured by its source (scenario, default, background,
stop), cuts where an action was cancelled, and markers for ignored and delayed tags.
Hover any bar in a browser for its details. The same picture can be drawn later from a
saved trace with ``mentorguide metrics TRACE.jsonl --timeline OUT.html``.
"""

from __future__ import annotations

import os
from pathlib import Path

from mentorguide.clock import VirtualClock
from mentorguide.experiment.metrics import compute_metrics
from mentorguide.experiment.runner import run_scenario
from mentorguide.experiment.timeline_html import write_timeline
from mentorguide.language import parse
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus

SCENARIO = (
    "<facial:joy> <anim:right_arm;wave;1> Hello, and welcome! <exh:soft_gripper> This "
    "soft gripper has no motors at all. <anim:right_arm;show_space;1> Its fingers "
    "<pose:right_arm;raised> are made of <anim:right_arm;count_on_fingers;1> silicone, "
    "with small air chambers inside. "
    "<facial:surprise> <pause:1.5> It can even pick up a potato chip without breaking it."
)


def main() -> None:
    profile = load_profile("mentor1")
    tour = load_corpus(bundled_corpus_path()).tour
    scenario = parse(SCENARIO, profile, tour)
    clock = VirtualClock()
    events = clock.run(run_scenario(scenario, "multiagent", profile, tour, clock=clock, seed=1))

    m = compute_metrics(events, profile)
    out = Path(os.environ.get("MENTORGUIDE_EXAMPLE_OUT", ".")) / "timeline.html"
    write_timeline(events, out, profile, title="A short scenario on the multi-agent system")
    print(f"{len(events)} trace events, {m.duration_s:.1f} s scenario")
    print(
        f"actions started: {m.total_actions}, interrupted: {m.interrupted}, "
        f"ignored: {m.ignored}, delayed: {m.delayed}"
    )
    print(
        f"right arm idle {m.idle('right_arm'):.1f} %, silent animation {m.silent_animation_s:.2f} s"
    )
    print(f"timeline: {out}")


if __name__ == "__main__":
    main()
