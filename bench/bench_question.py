"""Benchmark: how soon does the robot start answering a listener's question?

Measures, in real time on the simulated robot with the timing-model speech, the latency
the trace records on ``answer``: from the ``question`` event to the answer's first word.
Each run plays a short scenario, pauses it after its first sentence (an operator
``pause``), asks a question while speech is paused, and resumes; so the row measures the robot's
own reaction (answer made, validated, gaze and thinking gesture requested, the answer's
speech planned and started), not the wait for a sentence to end (a question mid-sentence
adds the rest of that sentence, by design). Rows:

* ``offline``: the offline answer (BM25-lite over the description);
* ``llm 300 ms``: the local chat-completions test server answering after 300 ms
  (``FakeChatServer``, loopback), with a 2 s answer timeout;
* reference: ``offline_answer`` called directly (making the answer, nothing else).

Targets (issue 14): offline ≤ 150 ms; with a 300 ms server ≤ 600 ms.

Run: ``python bench/bench_question.py [--runs 5]``
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import time

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import LoopClock, RealClock
from mentorguide.control import Dispatcher
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.generation.llm import OpenAIChatClient
from mentorguide.language import parse
from mentorguide.operator import parse_script_entry
from mentorguide.player.player import Player
from mentorguide.player.session import default_tour
from mentorguide.player.speech import open_speech
from mentorguide.profile import load_profile
from mentorguide.protocols import ChatClient
from mentorguide.questions import AnswerContext, offline_answer
from mentorguide.questions.flow import QuestionFlow, apply_commands
from mentorguide.trace import Trace

TARGETS_MS = {"offline": 150.0, "llm 300 ms": 600.0}
SCENARIO = "<facial:joy> Hi. <anim:right_arm;wave;1> This is our soft gripper."
DESCRIPTION = (
    "The soft gripper is made of silicone rubber. It weighs two hundred grams. "
    "Air pressure inflates its fingers, so it can hold an egg without breaking it."
)
QUESTION = "How much does it weigh?"
LLM_REPLY = "<facial:joy> It weighs <anim:head;nodding;1> two hundred grams."


async def _one(client: ChatClient | None) -> float:
    profile = load_profile("mentor1")
    tour = default_tour()
    clock = LoopClock()
    trace = Trace(clock.now)
    controller = Dispatcher(profile, SimRobot(profile), clock=clock, trace=trace, tour=tour)
    player = Player(controller, open_speech("model", clock), clock=clock, trace=trace)

    def context(said: str) -> AnswerContext:
        return AnswerContext(DESCRIPTION, profile, tour, "soft_gripper", narrative=said)

    flow = QuestionFlow(player, context, clock=clock, trace=trace, client=client, timeout=2.0)
    script = [
        parse_script_entry(entry)
        for entry in ("0.1 pause", f"0.9 question {QUESTION}", "2.5 resume")
    ]
    driver = asyncio.ensure_future(
        apply_commands(player, script, flow=flow, clock=clock, trace=trace)
    )
    await player.play(parse(SCENARIO, profile, tour))
    await driver
    (answer,) = trace.of("answer")
    return float(answer["latency"]) * 1000.0


async def _rows(runs: int) -> dict[str, list[float]]:
    rows: dict[str, list[float]] = {"offline": [], "llm 300 ms": []}
    for _ in range(runs):
        rows["offline"].append(await _one(None))
    reply = FakeReply(hang=0.3, body=FakeReply.answer(LLM_REPLY).body)
    with FakeChatServer(lambda request, index: reply) as server:
        async with OpenAIChatClient(server.base_url, "bench", max_retries=0) as client:
            for _ in range(runs):
                rows["llm 300 ms"].append(await _one(client))
    return rows


def _reference(runs: int) -> list[float]:
    profile = load_profile("mentor1")
    ctx = AnswerContext(DESCRIPTION, profile, default_tour(), "soft_gripper")
    out = []
    for _ in range(max(runs, 20)):
        t0 = time.perf_counter()
        offline_answer(QUESTION, ctx)
        out.append((time.perf_counter() - t0) * 1000.0)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    rows = RealClock().run(_rows(args.runs))
    reference = statistics.median(_reference(args.runs))
    print(f"{'row':<22}{'median ms':>10}{'max ms':>10}{'× ref':>9}{'target ms':>11}  ok")
    print(f"{'reference (answer)':<22}{reference:>10.2f}{'':>10}{1.0:>9.1f}{'':>11}")
    failed = False
    for name, samples in rows.items():
        median, worst = statistics.median(samples), max(samples)
        target = TARGETS_MS[name]
        ok = worst <= target
        failed |= not ok
        print(
            f"{name:<22}{median:>10.1f}{worst:>10.1f}{median / reference:>9.1f}"
            f"{target:>11.0f}  {'yes' if ok else 'NO'}"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
