"""A guided tour steered by an operator, with a navigation fault, in virtual time.

The behaviour tree of SPEC §10 runs the bundled laboratory tour on the simulated robot:
intro, three exhibits (safe state → drive to the stand → present), outro. A timed script
pauses the intro at the end of its sentence and resumes it, then skips the first
exhibit; the base fails once on its way to the soft gripper and gets there on the retry.
The whole tour simulates in a fraction of a second and prints what happened.
"""

from __future__ import annotations

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.guide import TourResult, TourRunner, parse_fault
from mentorguide.operator import parse_script_entry
from mentorguide.player.speech import TimingModel
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus
from mentorguide.trace import Trace

EXHIBITS = ["mentor1_robot", "soft_gripper", "3d_printer_lab"]
SCRIPT = ["3 pause", "8 resume", "30 skip"]
FAULTS = ["nav-once:soft_gripper"]


async def main() -> TourResult:
    profile = load_profile("mentor1")
    corpus = load_corpus(bundled_corpus_path())
    faults = parse_fault(FAULTS)
    tour = corpus.tour
    robot = SimRobot(
        profile,
        nav_faults=faults.nav_faults(tour),  # type: ignore[arg-type]
        base_speed=tour.base_speed,
        base_turn_rate=tour.base_turn_rate,
    )
    clock = LoopClock()
    runner = TourRunner(
        corpus,
        profile,
        robot,
        clock=clock,
        trace=Trace(clock.now),
        speech=TimingModel(clock, words=False),
        exhibits=EXHIBITS,
        script=[parse_script_entry(s) for s in SCRIPT],
    )
    print(runner.show_tree())
    return await runner.run()


if __name__ == "__main__":
    result = VirtualClock().run(main())
    for e in result.trace.events:
        if e["event"] in ("operator", "pause", "resume", "nav_done", "nav_fail", "exhibit_done"):
            what = {
                k: v
                for k, v in e.items()
                if k in ("command", "result", "exhibit", "outcome", "attempt", "offset")
            }
            print(f"{e['t']:7.1f} s  {e['event']:<13} {what}")
    print(f"tour {result.reason} after {result.duration:.1f} s of tour time")
    assert [r.outcome for r in result.records] == ["skipped", "presented", "presented"]
