"""Generation that avoids conflicts (SPEC §8), against a real local chat-completions server.

A tagging answer with a gesture the run would ignore goes back with that conflict as a
diagnostic (the tag, its word, the cause, the times); a server that never fixes it gets
the tag moved or dropped locally, and the metadata says so.
"""

from __future__ import annotations

import json
from pathlib import Path

from mentorguide.generation import ScenarioStore, generate_or_fallback, generate_scenario
from mentorguide.generation.conflicts import repair_conflicts
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.language import parse
from mentorguide.predict import simulate
from mentorguide.profile import Profile
from mentorguide.tour import Corpus

from .conftest import NARRATIVE, PARAMS, stage_client

GOOD = (
    "<anim:right_arm;wave;1> Good afternoon and welcome! <exh:quadruped_robot> In front of you "
    "is Pixel, our small four-legged robot. <anim:left_arm;count_on_fingers;1> It walks, trots "
    "and even jumps, and it keeps its balance on rough ground. Engineers use it to study how legs "
    "absorb impacts. <facial:question> Would you like to see it walk? Then please step a little "
    "closer and <look:quadruped_robot> watch its feet."
)
# the beckon comes while the wave still runs (equal priority, under 75 %): ignored
CONFLICTING = GOOD.replace(
    "afternoon and welcome!", "afternoon <anim:right_arm;beckon;1> and welcome!"
)


def test_the_conflicting_answer_is_predicted(profile: Profile, corpus: Corpus) -> None:
    [p] = simulate(CONFLICTING, profile=profile, tour=corpus.tour).predictions
    assert (p.outcome, p.canonical, p.word) == ("ignored", "<anim:right_arm;beckon;1>", "and")
    assert simulate(GOOD, profile=profile, tour=corpus.tour).predictions == ()


async def test_a_predicted_conflict_goes_back_to_the_llm_and_is_fixed(
    profile: Profile, corpus: Corpus, key_env: str, tmp_path: Path
) -> None:
    replies = [FakeReply.answer(NARRATIVE), FakeReply.answer(CONFLICTING), FakeReply.answer(GOOD)]
    store = ScenarioStore(tmp_path / "store")
    with FakeChatServer(replies) as server:
        async with stage_client(server, key_env) as llm:
            outcome = await generate_or_fallback(
                corpus.get("quadruped_robot"), PARAMS, client=llm, profile=profile,
                tour=corpus.tour, store=store,
            )  # fmt: skip
    requests = server.requests
    assert len(requests) == 3
    feedback = requests[2].messages[-1]["content"]
    assert "`<anim:right_arm;beckon;1>` before 'and'" in feedback
    assert "would be ignored: right_arm is busy with anim:right_arm;wave;1 until" in feedback
    assert " s (rule equal_priority_holds)" in feedback
    assert outcome.saved is not None and outcome.result is not None
    saved = outcome.saved.read_text()
    assert simulate(saved, profile=profile, tour=corpus.tour).predictions == ()
    meta = json.loads(outcome.saved.sidecar.read_text(encoding="utf-8"))
    c = meta["conflicts"]
    assert (c["rounds"], c["before"], c["after"], c["local"]) == ([1, 0], 1, 0, [])
    assert outcome.result.repair_rounds == 1


async def test_a_server_that_never_fixes_it_gets_a_local_repair(
    profile: Profile, corpus: Corpus, key_env: str
) -> None:
    replies = [FakeReply.answer(NARRATIVE)] + [FakeReply.answer(CONFLICTING)] * 3
    with FakeChatServer(replies) as server:
        async with stage_client(server, key_env) as llm:
            result = await generate_scenario(
                corpus.get("quadruped_robot"), PARAMS, client=llm, profile=profile,
                tour=corpus.tour, max_repair_rounds=2,
            )  # fmt: skip
    assert len(server.requests) == 4  # narrative, tagging, two repair rounds
    assert simulate(result.text, profile=profile, tour=corpus.tour).predictions == ()
    c = result.metadata()["conflicts"]
    assert c["rounds"] == [1, 1, 1] and c["before"] == 1 and c["after"] == 0
    [move] = c["local"]
    assert move["tag"] == "<anim:right_arm;beckon;1>" and move["from_word"] == "and"
    assert any("repaired locally" in n for n in result.notes)
    if move["to_word"] is not None:  # moved: still in the scenario, later
        assert "<anim:right_arm;beckon;1>" in result.text
    else:
        assert "beckon" not in result.text


async def test_max_conflicts_keeps_that_many(
    profile: Profile, corpus: Corpus, key_env: str
) -> None:
    replies = [FakeReply.answer(NARRATIVE), FakeReply.answer(CONFLICTING)]
    with FakeChatServer(replies) as server:
        async with stage_client(server, key_env) as llm:
            result = await generate_scenario(
                corpus.get("quadruped_robot"), PARAMS, client=llm, profile=profile,
                tour=corpus.tour, max_conflicts=1,
            )  # fmt: skip
    assert len(server.requests) == 2  # one conflict is allowed: no repair round
    assert result.conflicts["after"] == 1 and "beckon" in result.text


def test_local_repair_moves_a_tag_to_the_next_free_word(profile: Profile, corpus: Corpus) -> None:
    text = (
        "<anim:right_arm;wave;1> Hello <anim:right_arm;beckon;1> there, friends, welcome to "
        "the lab, it is good to see so many of you here today."
    )
    fixed = repair_conflicts(parse(text, profile, corpus.tour), profile, corpus.tour)
    assert (fixed.before, fixed.after) == (1, 0)
    [move] = fixed.moves
    assert move["from_word"] == "there" and move["to_word"] not in (None, "there")
    assert "<anim:right_arm;beckon;1>" in fixed.scenario.render()
    assert fixed.scenario.text == parse(text, profile, corpus.tour).text  # words unchanged


def test_a_tag_with_no_free_word_is_dropped(profile: Profile, corpus: Corpus) -> None:
    text = "<anim:right_arm;count_on_fingers;3> Hello <anim:right_arm;wave;1> there."
    fixed = repair_conflicts(parse(text, profile, corpus.tour), profile, corpus.tour)
    assert fixed.after == 0 and [m["to_word"] for m in fixed.moves] == [None]
    assert "wave" not in fixed.scenario.render()


async def test_offline_scenarios_have_no_predicted_conflicts(
    profile: Profile, corpus: Corpus
) -> None:
    for exhibit in corpus.exhibits:
        result = await generate_scenario(exhibit, profile=profile, tour=corpus.tour)
        assert result.conflicts["after"] == 0
        assert simulate(result.text, profile=profile, tour=corpus.tour).predictions == ()


async def test_offline_stages_go_straight_to_the_local_repair(
    profile: Profile, corpus: Corpus
) -> None:
    from mentorguide.generation import OfflineStages, StageContext

    class _Clumsy(OfflineStages):
        async def narrate(self, ctx: StageContext) -> str:
            return NARRATIVE

        async def tag(self, ctx: StageContext, narrative: str) -> str:
            return CONFLICTING

    result = await generate_scenario(
        "a four-legged robot", PARAMS, stages=_Clumsy(), profile=profile, tour=corpus.tour,
        exhibit_id="quadruped_robot",
    )  # fmt: skip
    assert result.repair_rounds == 0 and result.conflicts["rounds"] == []
    assert (result.conflicts["before"], result.conflicts["after"]) == (1, 0)
    assert simulate(result.text, profile=profile, tour=corpus.tour).predictions == ()
