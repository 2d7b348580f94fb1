"""Operator commands: parsing every channel's form, and the channel the tour consumes."""

from __future__ import annotations

import asyncio

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mentorguide.errors import MentorguideError, OperatorCommandError
from mentorguide.operator import (
    VERBS,
    CommandResult,
    OperatorChannel,
    OperatorCommand,
    parse_command,
    parse_json_command,
    parse_script_entry,
)


@pytest.mark.parametrize("verb", ["pause", "resume", "skip", "repeat", "stop", "preempt"])
def test_plain_verbs_parse(verb: str) -> None:
    cmd = parse_command(f"  {verb.upper()} ", source="keys")
    assert cmd == OperatorCommand(verb, "keys")  # type: ignore[arg-type]
    assert cmd.render() == verb


def test_goto_takes_one_exhibit_id() -> None:
    cmd = parse_command("goto soft_gripper")
    assert (cmd.verb, cmd.exhibit, cmd.render()) == ("goto", "soft_gripper", "goto soft_gripper")
    with pytest.raises(OperatorCommandError, match="goto takes one exhibit id"):
        parse_command("goto")
    with pytest.raises(OperatorCommandError, match="goto takes one exhibit id"):
        parse_command("goto a b")


def test_question_with_and_without_person() -> None:
    assert parse_command("question 2 How heavy is it?") == OperatorCommand(
        "question", "script", person="2", text="How heavy is it?"
    )
    assert parse_command("question What is it?").person is None
    assert parse_command("question #p7 Why?").person == "p7"
    with pytest.raises(OperatorCommandError, match="needs the text"):
        parse_command("question")


def test_unknown_and_extra_arguments_are_named() -> None:
    with pytest.raises(OperatorCommandError, match=r"unknown command 'jump'.*pause"):
        parse_command("jump")
    with pytest.raises(OperatorCommandError, match="'pause' takes no argument"):
        parse_command("pause now")
    with pytest.raises(OperatorCommandError, match="empty"):
        parse_command("   ")
    assert issubclass(OperatorCommandError, MentorguideError)
    assert issubclass(OperatorCommandError, ValueError)


def test_script_entries_carry_tour_time() -> None:
    cmd = parse_script_entry("12.5 goto exoskeleton")
    assert (cmd.at, cmd.verb, cmd.exhibit, cmd.source) == (12.5, "goto", "exoskeleton", "script")
    for bad in ("pause", "-1 pause", "nan pause", "x pause", "3"):
        with pytest.raises(OperatorCommandError, match="T COMMAND"):
            parse_script_entry(bad)


def test_json_forms() -> None:
    assert parse_json_command(b'{"command": "pause"}').verb == "pause"
    assert parse_json_command('{"command": "goto", "exhibit": "x"}').exhibit == "x"
    assert parse_json_command('{"command": "goto x"}').exhibit == "x"
    q = parse_json_command({"command": "question", "person": 3, "text": "Why?"}, source="console")
    assert (q.person, q.text, q.source) == ("3", "Why?", "console")
    for bad in (b"not json", b"[1]", b'{"cmd": "pause"}', b'{"command": 3}'):
        with pytest.raises(OperatorCommandError, match="operator command from zenoh"):
            parse_json_command(bad)
    with pytest.raises(OperatorCommandError, match="'exhibit' must be a string"):
        parse_json_command({"command": "goto", "exhibit": [1]})


@given(
    st.sampled_from(VERBS),
    st.from_regex(r"[a-z][a-z0-9_]{0,12}", fullmatch=True),
    st.text(
        st.characters(blacklist_categories=("Cs", "Cc", "Zs", "Zl", "Zp")), min_size=1, max_size=20
    ),
)
def test_json_round_trip(verb: str, exhibit: str, text: str) -> None:
    if verb == "goto":
        cmd = OperatorCommand("goto", "zenoh", exhibit=exhibit)
    elif verb == "question":
        cmd = OperatorCommand("question", "zenoh", text=text)
    else:
        cmd = OperatorCommand(verb, "zenoh")  # type: ignore[arg-type]
    assert parse_json_command(cmd.to_json()) == cmd
    assert parse_command(cmd.render(), source="zenoh") == cmd


async def test_channel_delivers_and_replies() -> None:
    channel = OperatorChannel()

    async def consume() -> list[str]:
        seen = []
        async for pending in channel:
            seen.append(pending.command.render())
            if pending.command.verb == "resume":
                pending.reply(CommandResult("not_paused", "the tour is not paused"))
            else:
                pending.reply(CommandResult.accepted())
        return seen

    consumer = asyncio.create_task(consume())
    ok = await channel.submit(OperatorCommand("pause"))
    refused = await channel.submit(OperatorCommand("resume"))
    assert ok.ok and not ok.conflict
    assert refused.code == "not_paused" and refused.conflict
    assert refused.to_json() == {
        "result": "not_paused",
        "ok": False,
        "message": "the tour is not paused",
    }
    channel.close()
    assert await consumer == ["pause", "resume"]
    late = await channel.submit(OperatorCommand("skip"))
    assert late.code == "no_tour"


async def test_close_answers_waiting_commands() -> None:
    channel = OperatorChannel()
    waiting = channel.submit_nowait(OperatorCommand("skip"))
    channel.close("tour over")
    assert (await waiting) == CommandResult("no_tour", "tour over")
    assert await channel.get() is None
