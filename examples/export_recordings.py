"""Export one run for Foxglove (MCAP), ROS 2 (rosbag2), ELAN (.eaf) and a spreadsheet (CSV).

Plays a short scenario on the simulated robot in virtual time, then writes its trace in
the four formats of ``mentorguide export`` and reads the MCAP file back to show what
Foxglove will find in it: one channel per agent, the robot's pose on ``/tf``, gaze and
pointing lines on ``/mentorguide/scene``. MCAP and rosbag2 need the export extra
(``pip install 'mentorguide[export]'``); without it they are skipped with that hint.
"""

from __future__ import annotations

import importlib.util
import os
from collections import Counter
from pathlib import Path

from mentorguide.export import INSTALL_HINT, export_trace
from mentorguide.player import run
from mentorguide.player.session import default_tour

SCENARIO = (
    "<facial:joy> <anim:right_arm;wave;1> Hello, and welcome! <exh:soft_gripper> This "
    "soft gripper has no motors at all. <look:audience> Its fingers are made of "
    "<anim:left_arm;count_on_fingers;1> silicone, with small air chambers inside."
)


def main() -> None:
    out = Path(os.environ.get("MENTORGUIDE_EXAMPLE_OUT", "."))
    tour = default_tour()
    events = run(SCENARIO, tour=tour, seed=1).trace.events
    print(f"{len(events)} trace events")
    have_extra = importlib.util.find_spec("mcap") and importlib.util.find_spec("rosbags")
    for name in ("run.mcap", "run_bag", "run.eaf", "run.csv"):
        if name in ("run.mcap", "run_bag") and not have_extra:
            print(f"  {name}: skipped (needs {INSTALL_HINT})")
            continue
        path = export_trace(events, out / name, tour=tour)
        size = (
            sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else path.stat().st_size
        )
        print(f"  {path}: {size / 1024:.1f} KiB")
    if have_extra:
        from mcap.reader import make_reader

        with (out / "run.mcap").open("rb") as fh:
            counts = Counter(ch.topic for _, ch, _ in make_reader(fh).iter_messages())
        print("MCAP channels (open the file in Foxglove: File → Open local file):")
        for topic, n in sorted(counts.items()):
            print(f"  {topic:<34} {n:4d} messages")


if __name__ == "__main__":
    main()
