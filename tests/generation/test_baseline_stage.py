"""The baseline annotation stage (SPEC §8): offline and against a local chat-completions server."""

from __future__ import annotations

from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.generation import ScenarioStore, generate_or_fallback, generate_scenario
from mentorguide.generation.fake_server import FakeChatServer, FakeReply
from mentorguide.generation.text import normalise
from mentorguide.language import parse
from mentorguide.language.baseline import check_baseline
from mentorguide.profile import Profile
from mentorguide.tour import Corpus

from .conftest import NARRATIVE, PARAMS, stage_client

GOOD = (
    "<facial:joy> <anim:right_arm;wave;1> Good afternoon and welcome! <facial:interest> "
    "<exh:quadruped_robot> In front of you is Pixel, our small four-legged robot. "
    "<facial:joy> <turn:audience> It walks, trots and even jumps, and it keeps its balance on "
    "rough ground. <facial:neutral> <look:listener> Engineers use it to study how legs absorb "
    "impacts. <facial:question> <anim:both_arms;shrug;1> Would you like to see it walk? "
    "<facial:joy> <pose:both_arms;neutral> Then please step a little closer and watch its feet."
)
# sentence 3 has two emotions, sentence 4 none
BAD = GOOD.replace("<facial:joy> <turn:audience>", "<facial:joy> <facial:sad> <turn:audience>")
BAD = BAD.replace("<facial:neutral> <look:listener>", "<look:listener>")


async def test_offline_baseline_scenarios_follow_the_format(
    profile: Profile, corpus: Corpus
) -> None:
    for exhibit in corpus.exhibits:
        result = await generate_scenario(
            exhibit, profile=profile, tour=corpus.tour, format="baseline"
        )
        assert result.format == "baseline" and result.conflicts == {}
        assert check_baseline(result.scenario, profile) == [], exhibit.id
        assert not result.scenario.has_errors


async def test_the_baseline_is_made_from_the_given_narrative(
    profile: Profile, corpus: Corpus
) -> None:
    multi = await generate_scenario(corpus.get("exoskeleton"), profile=profile, tour=corpus.tour)
    base = await generate_scenario(
        corpus.get("exoskeleton"), profile=profile, tour=corpus.tour, format="baseline",
        narrative=multi.narrative,
    )  # fmt: skip
    assert base.narrative == multi.narrative and base.narrative_given
    assert normalise(base.scenario.text) == normalise(multi.scenario.text)
    assert base.metadata()["format"] == "baseline"


async def test_the_baseline_prompt_and_its_repair_round(
    profile: Profile, corpus: Corpus, key_env: str
) -> None:
    replies = [FakeReply.answer(BAD), FakeReply.answer(GOOD)]
    with FakeChatServer(replies) as server:
        async with stage_client(server, key_env) as llm:
            result = await generate_scenario(
                corpus.get("quadruped_robot"), PARAMS, client=llm, profile=profile,
                tour=corpus.tour, format="baseline", narrative=NARRATIVE,
            )  # fmt: skip
    first, repair = server.requests  # no narrative request: it was given
    system = first.messages[0]["content"]
    assert "Exactly one emotion tag per sentence" in system
    assert "Exactly one other action tag per sentence" in system
    for default in ("<turn:audience>", "<look:listener>", "<pose:right_arm;neutral>"):
        assert default in system  # the default behaviours as explicit tags
    assert "count_on_fingers 3" in system  # the catalog, generated from the profile
    feedback = repair.messages[-1]["content"]
    assert "baseline format needs exactly one emotion tag" in feedback
    assert "<facial:joy>, <facial:sad>" in feedback
    assert result.repair_rounds == 1 and result.text == parse(GOOD, profile, corpus.tour).render()
    assert check_baseline(result.scenario, profile) == []


async def test_a_server_that_never_fixes_the_format_gets_it_fixed_locally(
    profile: Profile, corpus: Corpus, key_env: str
) -> None:
    replies = [FakeReply.answer(BAD)] * 3
    with FakeChatServer(replies) as server:
        async with stage_client(server, key_env) as llm:
            result = await generate_scenario(
                corpus.get("quadruped_robot"), PARAMS, client=llm, profile=profile,
                tour=corpus.tour, format="baseline", narrative=NARRATIVE,
            )  # fmt: skip
    assert len(server.requests) == 3
    assert check_baseline(result.scenario, profile) == []
    assert "<facial:sad>" not in result.text
    assert any("fixed locally" in n for n in result.notes)


async def test_russian_baseline_prompt(profile: Profile, corpus: Corpus, key_env: str) -> None:
    params = PARAMS.model_copy(update={"language": "ru"})
    replies = [FakeReply.answer("<facial:joy> <look:listener> Здравствуйте, друзья!")]
    with FakeChatServer(replies) as server:
        async with stage_client(server, key_env) as llm:
            result = await generate_scenario(
                corpus.get("exoskeleton"), params, client=llm, profile=profile,
                tour=corpus.tour, format="baseline", narrative="Здравствуйте, друзья!",
            )  # fmt: skip
    assert "Ровно один тег эмоции" in server.requests[0].messages[0]["content"]
    assert check_baseline(result.scenario, profile) == []


async def test_the_store_keeps_both_formats_apart(
    profile: Profile, corpus: Corpus, tmp_path: Path
) -> None:
    store = ScenarioStore(tmp_path)
    exhibit = corpus.get("soft_gripper")
    multi = await generate_or_fallback(exhibit, profile=profile, tour=corpus.tour, store=store)
    base = await generate_or_fallback(
        exhibit, profile=profile, tour=corpus.tour, store=store, format="baseline",
        narrative=multi.result.narrative if multi.result else None,
    )  # fmt: skip
    assert multi.saved is not None and base.saved is not None
    assert base.saved.path.name.startswith("baseline-") and multi.saved.path != base.saved.path
    assert store.load(exhibit.id, exhibit.generation).path == multi.saved.path  # type: ignore[union-attr]
    assert store.load(exhibit.id, exhibit.generation, "baseline").path == base.saved.path  # type: ignore[union-attr]
    assert [s.path for s in store.scenarios(exhibit.id)] == [multi.saved.path]


def test_generate_format_baseline_passes_lint_format_baseline(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], corpus: Corpus
) -> None:
    folder = corpus.get("mentor1_robot").folder
    assert main(["generate", str(folder), "--format", "baseline"]) == 0
    text = capsys.readouterr().out
    path = tmp_path / "b.txt"
    path.write_text(text, encoding="utf-8")
    tour = str(corpus.folder / "tour.toml")
    assert main(["lint", str(path), "--format", "baseline", "--tour", tour]) == 0
    assert "0 errors" in capsys.readouterr().out
