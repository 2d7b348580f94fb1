"""Live-view keys → operator commands (p r s R g q), with the result shown on screen."""

from __future__ import annotations

import asyncio

from mentorguide.guide.keys import KeyReader
from mentorguide.operator import CommandResult, OperatorChannel, OperatorCommand


class _View:
    notice = ""


async def test_keys_map_to_commands_and_goto_reads_an_id() -> None:
    channel = OperatorChannel()
    view = _View()
    keys = KeyReader(channel, view=view)
    assert keys.feed("p") == OperatorCommand("pause", "keys")
    assert keys.feed("R") == OperatorCommand("repeat", "keys")
    assert keys.feed("x") is None
    assert keys.feed("g") is None and "goto" in view.notice
    for ch in "soft_grx":
        keys.feed(ch)
    keys.feed("\x7f")  # backspace
    assert view.notice.startswith("goto: soft_gr")
    for ch in "ipper":
        keys.feed(ch)
    assert keys.feed("\r") == OperatorCommand("goto", "keys", exhibit="soft_gripper")
    got = [await channel.get() for _ in range(3)]
    assert [p.command.render() for p in got if p is not None] == [
        "pause",
        "repeat",
        "goto soft_gripper",
    ]
    got[0].reply(CommandResult("already_paused", "the tour is already paused"))  # type: ignore[union-attr]
    await asyncio.sleep(0)
    assert view.notice == "pause: already_paused — the tour is already paused"


async def test_without_a_terminal_the_reader_is_a_no_op() -> None:
    import io

    with KeyReader(OperatorChannel(), stream=io.StringIO()) as keys:
        assert keys._fd is None
