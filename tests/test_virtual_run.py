"""VirtualClock.run ends a run as asyncio.Runner does (it skips only the Runner's steps
with nothing to do), and a virtual loop's wake-up pipe, made at its first real wait,
still lets threads and signals in."""

from __future__ import annotations

import asyncio
import signal
import threading
from collections.abc import AsyncIterator

import pytest

from mentorguide.backends import conforms
from mentorguide.clock import VirtualClock
from mentorguide.protocols import RobotLiveness


def test_a_run_returns_the_value_and_raises_the_error_of_main() -> None:
    async def value() -> int:
        await asyncio.sleep(5)
        return 7

    async def error() -> None:
        await asyncio.sleep(1)
        raise LookupError("from main")

    assert VirtualClock().run(value()) == 7
    with pytest.raises(LookupError, match="from main"):
        VirtualClock().run(error())


def test_a_run_ends_what_main_left_behind_as_the_runner_does() -> None:
    seen: list[str] = []

    async def ticker() -> AsyncIterator[int]:
        try:
            yield 1
            yield 2
        finally:
            seen.append("generator closed")

    async def forever() -> None:
        try:
            await asyncio.sleep(1e6)
        except asyncio.CancelledError:
            seen.append("task cancelled")
            raise

    async def main() -> None:
        left = asyncio.ensure_future(forever())
        gen = ticker()
        await gen.__anext__()  # left suspended: the run's end closes it
        asyncio.get_running_loop().call_soon(seen.append, "queued at the end ran")
        await asyncio.sleep(0)
        assert not left.done()

    VirtualClock().run(main())
    assert sorted(seen) == ["generator closed", "queued at the end ran", "task cancelled"]


@pytest.mark.skipif(
    threading.current_thread() is not threading.main_thread(), reason="signals: main thread"
)
def test_ctrl_c_in_a_virtual_run_cancels_main_and_raises_keyboard_interrupt() -> None:
    cleaned: list[bool] = []

    async def main() -> None:
        try:
            signal.raise_signal(signal.SIGINT)
            await asyncio.sleep(10)
        finally:
            cleaned.append(True)

    with pytest.raises(KeyboardInterrupt):
        VirtualClock().run(main())
    assert cleaned == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


@pytest.mark.timeout(30)  # a loop that never wakes hangs: fail fast
@pytest.mark.parametrize("delay", [0.0, 0.0, 0.001, 0.02])
def test_a_thread_wakes_a_virtual_loop_that_waits_on_nothing_else(delay: float) -> None:
    """Before and after the loop's first real wait (when its pipe is made), many times."""
    runs = 25 if delay < 0.01 else 5

    async def main() -> int:
        loop = asyncio.get_running_loop()
        got = 0
        for _ in range(runs):
            fut: asyncio.Future[int] = loop.create_future()
            timer = threading.Timer(delay, loop.call_soon_threadsafe, (fut.set_result, 1))
            timer.start()
            got += await fut  # nothing else is scheduled: the loop waits for real
            timer.join()
        return got

    assert VirtualClock().run(main()) == runs


def test_conforms_answers_as_isinstance_once_per_class() -> None:
    class Alive:
        alive = True

        async def wait_lost(self) -> None: ...

        async def wait_alive(self, timeout: float) -> bool:
            return True

    class Mute:
        pass

    for obj in (Alive(), Mute(), Alive()):
        assert conforms(obj, RobotLiveness) is isinstance(obj, RobotLiveness)
    assert conforms(Alive(), RobotLiveness) and not conforms(Mute(), RobotLiveness)
