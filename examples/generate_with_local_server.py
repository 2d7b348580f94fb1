"""The two-stage LLM pipeline against a local OpenAI-compatible server.

A scripted chat-completions server runs on 127.0.0.1 (a stand-in for Ollama, vLLM or the
llama.cpp server; point ``base_url`` at yours instead). Its tagging answer contains a
hallucinated emotion and an exhibit that does not exist, so the pipeline sends the
validator's diagnostics back for one repair round; the repaired answer is clean. Every
request the server received is listed at the end.
"""

from __future__ import annotations

import asyncio

from mentorguide.generation import OpenAIChatClient, generate_scenario
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.profile import load_profile
from mentorguide.tour import GenerationParams, bundled_corpus_path, load_corpus

NARRATIVE = (
    "Hello, young engineers! In front of you is Pixel, our four-legged robot. It walks, trots "
    "and even jumps, and it keeps its balance five hundred times a second. Would you like to "
    "see it dance?"
)
FIRST_TRY = (
    "<anim:right_arm;wave;1> Hello, young engineers! <exh:robot_dog> In front of you is Pixel, "
    "our four-legged robot. It walks, trots and even jumps, <facial:excited> and it keeps its "
    "balance five hundred times a second. Would you like to see it dance?"
)
REPAIRED = (
    "<anim:right_arm;wave;1> Hello, young engineers! <exh:quadruped_robot> In front of you is "
    "Pixel, our four-legged robot. <anim:left_arm;count_on_fingers;1> It walks, trots and even "
    "jumps, <facial:surprise> and it keeps its balance five hundred times a second. "
    "<facial:question> Would you like to see it dance?"
)


async def main() -> None:
    profile = load_profile("mentor1")
    corpus = load_corpus(bundled_corpus_path())
    replies = [FakeReply.answer(NARRATIVE), FakeReply.answer(FIRST_TRY), FakeReply.answer(REPAIRED)]
    with FakeChatServer(replies) as server:
        async with OpenAIChatClient(server.base_url, "llama3", timeout=5.0) as llm:
            result = await generate_scenario(
                corpus.get("quadruped_robot"),
                GenerationParams(length=200, style="humorous", audience="schoolchildren"),
                client=llm,
                profile=profile,
                tour=corpus.tour,
                progress=lambda s: print(f"· {s}"),
            )
    print(f"\n{result.text}\n")
    print(f"repair rounds: {result.repair_rounds}; first answer's errors:")
    for d in result.lint_rounds[0]:
        if d.severity == "error":
            print(f"  {d.code}: {d.message}")
    print("requests the server received:")
    for i, request in enumerate(server.requests, start=1):
        roles = ",".join(m["role"] for m in request.messages)
        print(f"  {i}. {request.path} model={request.body['model']} messages={roles}")


if __name__ == "__main__":
    asyncio.run(main())
