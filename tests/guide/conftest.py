"""A short two-exhibit corpus for real-time tours (two processes, Zenoh, ROS)."""

from __future__ import annotations

import subprocess
from pathlib import Path

from _support import spawn

SHORT_TOUR = """\
name = "Short test tour"
robot_start = [0.0, 0.0, 0.0]
audience = [[2.0, 0.0, 1.6], [2.2, 0.8, 1.6]]
base_speed = 1.0
base_turn_rate = 180.0
recover_timeout = 5.0

[intro]
text = "<facial:joy> Hello everyone."

[outro]
text = "Goodbye <anim:right_arm;wave;1> now."

[[exhibit]]
id = "first"
title = "The first exhibit"
position = [0.5, 1.0, 1.0]
stand = [0.0, 0.0, 0.0]

[[exhibit]]
id = "second"
title = "The second exhibit"
position = [1.5, -0.8, 1.0]
stand = [1.0, 0.0, 0.0]
"""

SCENARIOS = {
    "first": "This <exh:first> is the first. It is small.",
    "second": "And <facial:surprise> here is the second. <anim:head;nodding;1> Nice.",
}


THIRD = """
[[exhibit]]
id = "third"
title = "The third exhibit"
position = [2.0, 1.5, 1.0]
"""


def short_corpus(root: Path, *, third: bool = False, base_speed: float = 1.0) -> Path:
    """Write the short corpus under ``root`` and return its folder; ``third`` adds an
    exhibit without a stand (presented from wherever the robot is then)."""
    folder = root / "short"
    folder.mkdir(parents=True, exist_ok=True)
    text = SHORT_TOUR.replace("base_speed = 1.0", f"base_speed = {base_speed}")
    (folder / "tour.toml").write_text(text + (THIRD if third else ""), encoding="utf-8")
    scenarios = {**SCENARIOS, "third": "Over there <exh:third> is the third."}
    for exhibit_id, text in scenarios.items():
        if exhibit_id == "third" and not third:
            continue
        sub = folder / exhibit_id
        sub.mkdir(exist_ok=True)
        (sub / "meta.toml").write_text(
            f'id = "{exhibit_id}"\ntitle = "{exhibit_id}"\nlanguage = "en"\n'
            "position = [1.0, 0.0, 1.0]\n",
            encoding="utf-8",
        )
        (sub / "description.txt").write_text(f"The {exhibit_id} exhibit.", encoding="utf-8")
        (sub / "scenario.txt").write_text(text, encoding="utf-8")
    return folder


def start_tour_over_zenoh(
    corpus: Path, endpoint: str, trace: Path, *extra: str
) -> subprocess.Popen[str]:
    """``mentorguide tour CORPUS --backend zenoh EXTRA`` against the robot at ``endpoint``."""
    return spawn(
        "tour", str(corpus), "--backend", "zenoh", "--zenoh-endpoint", endpoint, "--quiet",
        "--trace", str(trace), *extra,
    )  # fmt: skip
