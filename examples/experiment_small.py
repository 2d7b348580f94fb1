"""The paper's experiment in miniature: two exhibits, baseline vs multi-agent, Table 3.

Each exhibit of the bundled corpus has the same narrative twice: ``scenario.txt`` tagged
for the multi-agent system and ``baseline.txt`` tagged the baseline's way (one emotion
and one other action per sentence). ``run_experiment`` plays both on the simulated
MENTOR-1 robot in virtual time, through the same player and speech timing model, for a
few seeds, and measures every run from its trace alone. The table is the paper's
Table 3 layout; the HTML report shows both systems' timelines one above the other.
"""

from __future__ import annotations

import os
from pathlib import Path

from mentorguide.experiment.report import format_table, write_report
from mentorguide.experiment.runner import run_experiment
from mentorguide.profile import load_profile
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus


def main() -> None:
    profile = load_profile("mentor1")
    full = load_corpus(bundled_corpus_path())
    keep = {"quadruped_robot", "soft_gripper"}
    corpus = Corpus(
        folder=full.folder,
        tour=full.tour,
        exhibits=tuple(e for e in full.exhibits if e.id in keep),
    )
    out = Path(os.environ.get("MENTORGUIDE_EXAMPLE_OUT", ".")) / "experiment_small"

    result = run_experiment(corpus, profile, seeds=2, out=out)
    print(format_table(result))

    old, new = result.mean("baseline"), result.mean("multiagent")
    print()
    print(f"interrupted actions: {old['interrupted']:.2f} -> {new['interrupted']:.2f}")
    print(f"total actions:       {old['total_actions']:.2f} -> {new['total_actions']:.2f}")
    report = write_report(result, profile, out, corpus_name=corpus.tour.name)
    print(f"report: {report} ({len(result.runs)} runs, {result.wall_s:.2f} s wall)")


if __name__ == "__main__":
    main()
