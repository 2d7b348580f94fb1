"""People over Zenoh: the wire format, and a real two-process run where another process
publishes the audience and the gaze of a ``sim-robot --zenoh`` follows it."""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import textwrap

import pytest

from mentorguide.backends.conversions.zenoh import ZenohKeys, from_people, to_people
from mentorguide.errors import BackendError
from mentorguide.protocols import Person


def test_people_round_trip() -> None:
    people = [Person("p1", (2.0, 0.5, 1.6)), Person("p2", (3.0, -1.0, 1.7), engaged=False)]
    assert from_people(to_people(people)) == people
    assert ZenohKeys("mentor_1").people == "mentorguide/mentor_1/people"


@pytest.mark.parametrize(
    ("payload", "expected"),
    [
        (b"{", "expected JSON"),
        (b'{"id": "p1"}', "JSON list of persons"),
        (b'[{"head": [1, 2, 3]}]', "'id' must be"),
        (b'[{"id": "p", "head": [1, 2]}]', "'head' must be [x, y, z]"),
        (b'[{"id": "p", "head": [1, 2, 1000]}]', "within 100 m"),
        (b'[{"id": "p", "head": [1, 2, 3], "engaged": 1}]', "true or false"),
    ],
)
def test_a_bad_people_message_is_refused_whole(payload: bytes, expected: str) -> None:
    with pytest.raises(BackendError, match=expected.replace("[", r"\[").replace("]", r"\]")):
        from_people(payload)


zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh is not installed")

from mentorguide.audience.zenoh import ZenohPeople  # noqa: E402
from mentorguide.backends import open_backend  # noqa: E402
from mentorguide.clock import LoopClock  # noqa: E402
from mentorguide.control import check_trace  # noqa: E402
from mentorguide.language import parse  # noqa: E402
from mentorguide.player.session import play_on  # noqa: E402
from mentorguide.profile import Profile  # noqa: E402

from ..backends.conftest import RobotProcess, free_port, start_sim_robot  # noqa: E402

_PUBLISHER = textwrap.dedent(
    """
    import asyncio, sys
    from mentorguide.audience import ScriptedPeople, Track
    from mentorguide.audience.zenoh import publish_people
    from mentorguide.clock import LoopClock

    walker = Track("walker", True, ((0.0, 2.0, -1.5, 1.6), (12.0, 2.0, 1.5, 1.6), (60.0, 2.0, 1.5, 1.6)))

    async def main():
        clock = LoopClock()
        n = await publish_people(ScriptedPeople([walker]), sys.argv[1], clock=clock, until=60.0)
        print("published", n, flush=True)

    asyncio.run(main())
    """
)


@pytest.mark.zenoh
async def test_people_published_by_another_process_move_the_gaze(profile: Profile) -> None:
    ep = f"tcp/127.0.0.1:{free_port()}"
    robot: RobotProcess = start_sim_robot("--zenoh", ep)
    publisher = subprocess.Popen(
        [sys.executable, "-c", _PUBLISHER, ep],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ),
    )
    try:
        async with (
            asyncio.timeout(40),
            open_backend("zenoh", profile, endpoint=ep) as actuator,
            await ZenohPeople.open(ep) as people,
        ):
            for _ in range(100):  # until the publisher's first message arrives
                if people.people(0.0):
                    break
                await asyncio.sleep(0.1)
            assert people.people(0.0), "no people message arrived from the publisher"
            text = "We look around the laboratory together. " * 3

            result = await play_on(
                actuator,
                parse(text, profile),
                profile=profile,
                clock=LoopClock(),
                people=people,
                seed=1,
            )
    finally:
        publisher.kill()
        publisher.communicate()
        robot.terminate()
    looks = [e for e in result.events if e["event"] == "start" and e["action"] == "look:listener"]
    assert len(looks) >= 2
    assert {e["person"] for e in looks} == {"walker"}
    ys = [e["target"][1] for e in looks]
    assert ys == sorted(ys) and ys[-1] - ys[0] > 0.5  # the robot's gaze followed the walker
    assert check_trace(result.events, profile) == []


@pytest.mark.zenoh
async def test_a_bad_message_is_dropped_whole_and_an_old_list_counts_as_nobody() -> None:
    from mentorguide.backends.zenoh import import_zenoh, zenoh_config

    zenoh_mod = import_zenoh()
    ep = f"tcp/127.0.0.1:{free_port()}"
    router = zenoh_mod.open(zenoh_config(mode="peer", listen=[ep]))
    publisher = zenoh_mod.open(zenoh_config(mode="client", connect=[ep]))
    key = ZenohKeys("mentor_1").people
    try:
        async with await ZenohPeople.open(ep, max_age=0.6) as people:
            await asyncio.sleep(0.3)  # the subscription reaches the router
            publisher.put(key, b'[{"id": "p1", "head": [1, 2]}]')
            publisher.put(key, to_people([Person("p2", (2.0, 0.0, 1.6))]))
            for _ in range(50):
                if people.received:
                    break
                await asyncio.sleep(0.05)
            assert people.rejected == 1 and [p.id for p in people.people(0.0)] == ["p2"]
            await asyncio.sleep(0.8)  # the publisher went quiet: nobody is tracked
            assert people.people(0.0) == []
    finally:
        publisher.close()
        router.close()
