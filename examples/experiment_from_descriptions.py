"""The experiment from exhibit descriptions alone: one narrative, two scenarios, Table 3.

For each exhibit the offline generator writes the narrative once, then tags it twice:
for the multi-agent system (simulated, so no tag would be lost) and in the paper's
baseline format (one emotion tag and one other action tag per sentence). Both are kept
in a scenario store, so a second run reads them back and generates nothing. Then the
usual experiment plays both on the simulated robot and prints Table 3 and where each
scenario came from.
"""

from __future__ import annotations

import asyncio
import tempfile
from pathlib import Path

from mentorguide.experiment.report import format_sources, format_table
from mentorguide.experiment.runner import run_experiment
from mentorguide.experiment.sources import prepare_scenarios
from mentorguide.generation import ScenarioStore
from mentorguide.profile import load_profile
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus


def main() -> None:
    profile = load_profile("mentor1")
    full = load_corpus(bundled_corpus_path())
    keep = {"quadruped_robot", "soft_gripper"}
    # only the descriptions (and meta) are used: drop the hand-written files
    corpus = Corpus(
        folder=full.folder,
        tour=full.tour,
        exhibits=tuple(
            e.model_copy(update={"scenario": None, "baseline": None})
            for e in full.exhibits
            if e.id in keep
        ),
    )
    with tempfile.TemporaryDirectory() as tmp:
        store = ScenarioStore(Path(tmp) / "store")
        sources = asyncio.run(prepare_scenarios(corpus, profile, store, progress=print))
        again = asyncio.run(prepare_scenarios(corpus, profile, store))  # read back
        assert all(s.origin == "store" for s in again.values())
        result = run_experiment(
            corpus,
            profile,
            seeds=2,
            scenarios={key: s.text for key, s in sources.items()},
            sources={
                e: {sys: s.to_json() for (ex, sys), s in sources.items() if ex == e} for e in keep
            },
        )
    print(format_table(result))
    print(format_sources(result))


if __name__ == "__main__":
    main()
