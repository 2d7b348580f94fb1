"""Play a scenario on the simulated robot: each tag fires on its word.

The player speaks the spoken text through the timing model (no voice needed), and when
speech reaches the word that follows a tag, the tag's action goes to the multi-agent
dispatcher, which runs it on the simulated MENTOR-1. In virtual time the 10-second
scenario plays in milliseconds; the trace shows each request at its planned speech time,
then the agents settling and the limbs going to the safe pose before ``done``.
"""

from __future__ import annotations

from mentorguide.player import run

SCENARIO = (
    "<facial:joy> <anim:right_arm;wave;1> Hello and welcome to the laboratory! "
    "<exh:mentor1_robot> This is me, MENTOR-1, <anim:head;nodding;1> your guide today. "
    "<pause:0.5> <facial:sly> <anim:both_arms;shrug;1> I do not bite."
)


def main() -> None:
    result = run(SCENARIO, fast=True, seed=0)
    print(f"played in {result.duration:.2f} s of robot time, {result.cues} tags sent\n")
    print("  t (s)   event     action")
    for e in result.trace.events:
        if e["event"] in ("speech_start", "speech_end", "done"):
            print(f"  {e['t']:6.2f}  {e['event']}")
        elif e["event"] == "request" and e.get("source") == "scenario" and "offset" in e:
            print(f"  {e['t']:6.2f}  request   {e['action']:<28} (planned {e['planned_t']:.2f})")
        elif e["event"] == "start" and e.get("source") != "scenario":
            print(f"  {e['t']:6.2f}  start     {e['action']:<28} ({e['source']})")
    print()
    for line in result.summary.lines():
        print(" ", line)


if __name__ == "__main__":
    main()
