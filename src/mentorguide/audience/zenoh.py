"""The live audience over Zenoh: tracked people on ``mentorguide/<robot_id>/people``.

Any perception stack can feed the robot's gaze by putting a JSON list of persons
(``[{"id": "p1", "head": [x, y, z], "engaged": true}, …]``, room frame, metres) on the
key, as often as it tracks (10 Hz is plenty). :class:`ZenohPeople` subscribes and
answers :meth:`~ZenohPeople.people` with the last list received; a list older than
``max_age`` seconds counts as nobody tracked (the publisher stopped), and a malformed
message is dropped (counted in ``rejected``), never half-applied.
:func:`publish_people` replays a scripted audience on the key, for demos and tests.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Sequence
from typing import Any

from mentorguide.backends._bridge import LoopBridge
from mentorguide.backends.conversions.zenoh import ZenohKeys, from_people, to_people
from mentorguide.errors import BackendError
from mentorguide.protocols import Clock, PeopleSource, Person

__all__ = ["DEFAULT_MAX_AGE", "ZenohPeople", "publish_people"]

DEFAULT_MAX_AGE = 2.0
"""Seconds after which the last people message no longer counts (publisher gone)."""


class ZenohPeople:
    """A :class:`~mentorguide.protocols.PeopleSource` fed by the Zenoh ``people`` key.

    Open it with ``await ZenohPeople.open(endpoint, robot=...)`` (a client session of
    its own, like the controller's) and :meth:`aclose` it; or :meth:`attach` it to a
    session that is already open.
    """

    def __init__(self, *, max_age: float = DEFAULT_MAX_AGE) -> None:
        self.max_age = max_age
        self.received = 0
        self.rejected = 0
        self._latest: list[Person] = []
        self._at: float | None = None
        self._session: Any = None
        self._owned = False
        self._sub: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None

    @classmethod
    async def open(
        cls,
        endpoint: str,
        *,
        robot: str = "mentor_1",
        max_age: float = DEFAULT_MAX_AGE,
        **security: Any,
    ) -> ZenohPeople:
        """``security``: ``allow_remote``, ``config_file`` (see ``backends.zenoh``)."""
        from mentorguide.backends.zenoh import open_client

        self = cls(max_age=max_age)
        session = await open_client(endpoint, **security)
        self._owned = True
        self.attach(session, robot)
        return self

    def attach(self, session: Any, robot: str) -> None:
        """Subscribe on ``session`` to the ``people`` key of ``robot``."""
        self._session = session
        self._loop = asyncio.get_running_loop()
        bridge = LoopBridge(self._loop)

        def on_sample(sample: Any) -> None:
            payload = bytes(sample.payload.to_bytes())
            try:
                people = from_people(payload)
            except BackendError:
                bridge.call(self._reject)
                return
            bridge.call(self._update, people)

        self._sub = session.declare_subscriber(ZenohKeys(robot).people, on_sample)

    def _reject(self) -> None:
        self.rejected += 1

    def _update(self, people: list[Person]) -> None:
        self.received += 1
        self._latest = people
        assert self._loop is not None
        self._at = self._loop.time()

    def people(self, t: float) -> list[Person]:
        """The last list received, or nobody when it is older than ``max_age``."""
        if self._at is None or self._loop is None:
            return []
        if self._loop.time() - self._at > self.max_age:
            return []
        return list(self._latest)

    async def aclose(self) -> None:
        sub, session, owned = self._sub, self._session, self._owned
        self._sub = self._session = None

        def close() -> None:
            if sub is not None:
                with contextlib.suppress(Exception):
                    sub.undeclare()
            if owned and session is not None:
                session.close()

        await asyncio.to_thread(close)

    async def __aenter__(self) -> ZenohPeople:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()


async def publish_people(
    source: PeopleSource,
    endpoint: str,
    *,
    robot: str = "mentor_1",
    clock: Clock,
    until: float,
    rate_hz: float = 10.0,
) -> int:
    """Put ``source``'s people on the ``people`` key at ``rate_hz`` until clock time
    ``until`` (a perception stack stand-in); returns the number of messages put."""
    from mentorguide.backends.zenoh import open_client

    session: Any = await open_client(endpoint)
    key = ZenohKeys(robot).people
    sent = 0
    try:
        while clock.now() <= until:
            people: Sequence[Person] = source.people(clock.now())
            await asyncio.to_thread(session.put, key, to_people(people))
            sent += 1
            await clock.sleep(1.0 / rate_hz)
    finally:
        await asyncio.to_thread(session.close)
    return sent
