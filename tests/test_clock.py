"""Virtual time jumps from timer to timer, deterministically; real time really waits."""

from __future__ import annotations

import asyncio
import time

from mentorguide.clock import LoopClock, RealClock, VirtualClock, VirtualEventLoop


def test_virtual_time_jumps_to_each_timer_in_order() -> None:
    clock = VirtualClock()
    woke: list[tuple[str, float]] = []

    async def sleeper(name: str, t: float) -> None:
        await clock.sleep_until(t)
        woke.append((name, clock.now()))

    async def main() -> float:
        clock.start()
        await asyncio.gather(sleeper("late", 70.0), sleeper("early", 0.25), sleeper("mid", 3.5))
        return clock.now()

    started = time.perf_counter()
    end = clock.run(main())
    assert time.perf_counter() - started < 1.0  # 70 virtual seconds, not real ones
    assert woke == [("early", 0.25), ("mid", 3.5), ("late", 70.0)]
    assert end == 70.0


def test_asyncio_timeout_follows_virtual_time() -> None:
    clock = VirtualClock()

    async def main() -> tuple[bool, float]:
        clock.start()
        try:
            async with asyncio.timeout(2.0):
                await asyncio.sleep(1000.0)
        except TimeoutError:
            return True, clock.now()
        return False, clock.now()

    assert clock.run(main()) == (True, 2.0)


def test_call_at_and_sleep_until_past_time() -> None:
    clock = VirtualClock()

    async def main() -> list[float]:
        clock.start()
        seen: list[float] = []
        done = asyncio.Event()
        clock.call_at(5.0, lambda: (seen.append(clock.now()), done.set()))
        await done.wait()
        await clock.sleep_until(1.0)  # already past: returns at once
        seen.append(clock.now())
        assert clock.is_virtual
        return seen

    assert clock.run(main()) == [5.0, 5.0]


def test_same_program_gives_same_times_twice() -> None:
    async def program(clock: LoopClock) -> list[float]:
        clock.start()
        out = []
        for d in (0.1, 0.7, 2.2):
            await clock.sleep(d)
            out.append(round(clock.now(), 9))
        return out

    a = VirtualClock()
    b = VirtualClock()
    assert a.run(program(a)) == b.run(program(b)) == [0.1, 0.8, 3.0]


def test_real_clock_really_waits() -> None:
    clock = RealClock()

    async def main() -> float:
        clock.start()
        await clock.sleep(0.05)
        assert not clock.is_virtual
        return clock.now()

    assert clock.run(main()) >= 0.045


def test_virtual_loop_still_serves_threads() -> None:
    async def main() -> int:
        return await asyncio.to_thread(lambda: 41 + 1)

    with asyncio.Runner(loop_factory=VirtualEventLoop) as runner:
        assert runner.run(main()) == 42


def test_virtual_times_do_not_depend_on_when_the_run_starts() -> None:
    """Two timers due at the same relative moment tie exactly, whatever the origin."""

    async def program(clock: LoopClock) -> list[tuple[str, float]]:
        clock.start()
        order: list[tuple[str, float]] = []
        done = asyncio.Event()

        def fire(name: str) -> None:
            order.append((name, clock.now()))
            if len(order) == 2:
                done.set()

        # the same moment reached along two arithmetic paths (0.1 + 0.2 + 10 vs 0.3 + 10)
        clock.call_at(0.1 + 0.2 + 10.0, lambda: fire("first"))
        clock.call_at(0.3 + 10.0, lambda: fire("second"))
        await done.wait()
        return order

    async def fresh_and_late() -> tuple[list[tuple[str, float]], list[tuple[str, float]]]:
        a = await program(LoopClock())
        await asyncio.sleep(212.2 + 1e-7)  # a second run starting at an awkward moment
        b = await program(LoopClock())
        return a, b

    a, b = VirtualClock().run(fresh_and_late())
    assert a == b
    assert [name for name, _ in a] == ["first", "second"]


def test_a_timer_beyond_the_grid_waits_instead_of_raising() -> None:
    """``--operator '1e308 pause'`` slept until 1e308 s: the grid's round() overflowed
    and the script's task died with an OverflowError traceback ('Task exception was
    never retrieved'). A timer that far away is simply never reached."""

    async def main() -> tuple[bool, float]:
        clock = LoopClock()
        far = asyncio.ensure_future(clock.sleep_until(1e308))
        farther = asyncio.ensure_future(asyncio.sleep(float("inf")))
        await clock.sleep(2.0)
        waiting = not far.done() and not farther.done()
        far.cancel()
        farther.cancel()
        await asyncio.gather(far, farther, return_exceptions=True)
        return waiting, clock.now()

    waiting, now = VirtualClock().run(main())
    assert waiting and now == 2.0


def test_scaled_time_runs_faster_than_the_wall_clock_and_really_waits() -> None:
    from mentorguide.clock import ScaledClock

    clock = ScaledClock(10.0)

    async def main() -> tuple[float, bool]:
        clock.start()
        await clock.sleep(2.0)  # 2 s of loop time = 0.2 s of wall time
        return clock.now(), clock.is_virtual

    started = time.perf_counter()
    now, virtual = clock.run(main())
    wall = time.perf_counter() - started
    assert now >= 2.0 and not virtual
    assert 0.15 <= wall < 1.5  # it waited, a tenth as long


def test_scaled_clock_keeps_timer_order_and_timeouts() -> None:
    from mentorguide.clock import ScaledClock

    clock = ScaledClock(50.0)
    woke: list[str] = []

    async def sleeper(name: str, t: float) -> None:
        await clock.sleep_until(t)
        woke.append(name)

    async def main() -> bool:
        clock.start()
        await asyncio.gather(sleeper("late", 3.0), sleeper("early", 0.5), sleeper("mid", 1.5))
        try:
            async with asyncio.timeout(1.0):
                await asyncio.sleep(100.0)
        except TimeoutError:
            return True
        return False

    assert clock.run(main())
    assert woke == ["early", "mid", "late"]


def test_scaled_clock_refuses_a_scale_that_is_not_positive() -> None:
    import pytest

    from mentorguide.clock import ScaledClock

    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="scale must be a number > 0"):
            ScaledClock(bad)


def test_peek_reads_the_clock_from_another_thread() -> None:
    import threading

    clock = RealClock()
    seen: list[float] = []

    async def main() -> float:
        clock.start()
        await asyncio.sleep(0.05)
        thread = threading.Thread(target=lambda: seen.append(clock.peek()))
        thread.start()
        thread.join()
        return clock.now()

    assert LoopClock().peek() == 0.0  # not started
    end = clock.run(main())
    assert 0.04 <= seen[0] <= end


def _wakeup_program(lazy: bool | str, seed: int) -> tuple[list[tuple[float, str]], int]:
    """Chains of steps each woken by a timer (as a sleeping task is), among plain timers
    and queued callbacks at coinciding instants; returns what ran when, and the passes."""
    import random

    rng = random.Random(seed)
    log: list[tuple[float, str]] = []
    passes = [0]

    async def main() -> None:
        loop = asyncio.get_running_loop()
        assert isinstance(loop, VirtualEventLoop)
        run_once = loop._run_once  # type: ignore[attr-defined]

        def counted() -> None:
            passes[0] += 1
            run_once()

        loop._run_once = counted  # type: ignore[attr-defined]
        done = loop.create_future()
        left = [6]

        def chain(name: str, steps: int) -> None:
            handle: list[asyncio.Handle | None] = [None]
            # what each step does, drawn now: "ahead" runs a step early only when it
            # queues no callback (what it does must not depend on the loop's time)
            does = [
                (rng.random() < 0.3, rng.random() < 0.2, rng.choice([0.25, 0.25, 0.5, 0.125]))
                for _ in range(steps)
            ]

            def step(now: float | None = None) -> None:
                t = loop.time() if now is None else now  # (ahead: the time it would run at)
                log.append((t, f"{name} step"))
                nonlocal steps
                soon, timer, wait = does[-steps]
                steps -= 1
                if soon:
                    loop.call_soon(lambda: log.append((loop.time(), f"{name} soon")))
                if timer:
                    loop.call_at(t + 0.5, lambda: log.append((loop.time(), f"{name} timer")))
                if steps == 0:
                    left[0] -= 1
                    if left[0] == 0:
                        done.set_result(None)
                    return
                at = t + wait

                def wake() -> None:
                    loop.call_soon(step)

                if lazy == "ahead":  # the next step run now when it would run alone next
                    due = loop.lone_step_due(at)
                    if due is not None and not does[-steps][0]:
                        step(due)
                    else:
                        handle[0] = loop.call_lazy_step_at(at, step, handle[0])
                elif lazy == "step":  # the step's own handle, scheduled again
                    handle[0] = loop.call_lazy_step_at(at, step, handle[0])
                elif lazy:
                    loop.call_lazy_at(at, wake)
                else:
                    loop.call_at(at, wake)

            loop.call_soon(step)

        for i in range(6):
            chain(f"c{i}", rng.randint(3, 20))
        await done

    VirtualClock().run(main)
    return log, passes[0]


def test_lazy_timers_run_as_timers_would_in_fewer_passes() -> None:
    for seed in range(60):
        by_timers, passes = _wakeup_program(lazy=False, seed=seed)
        by_lazy, lazy_passes = _wakeup_program(lazy=True, seed=seed)
        by_steps, step_passes = _wakeup_program(lazy="step", seed=seed)
        by_ahead, _ = _wakeup_program(lazy="ahead", seed=seed)
        assert by_lazy == by_timers
        assert by_steps == by_timers
        assert by_ahead == by_timers
        assert lazy_passes < passes
        assert step_passes < passes


def test_a_lazy_step_cancelled_before_or_after_its_timer_never_runs() -> None:
    async def main() -> list[str]:
        loop = asyncio.get_running_loop()
        assert isinstance(loop, VirtualEventLoop)
        ran: list[str] = []
        early = loop.call_lazy_step_at(loop.time() + 1.0, lambda: ran.append("early"))
        early.cancel()
        woken = loop.call_lazy_step_at(loop.time() + 2.0, lambda: ran.append("woken"))
        seen: list[bool] = []

        def cancel_it() -> None:  # due with it: runs after its wake-up, before its step
            seen.append(woken.woken())
            woken.cancel()

        loop.call_at(loop.time() + 2.0, cancel_it)
        loop.call_lazy_step_at(loop.time() + 3.0, lambda: ran.append("kept"))
        await asyncio.sleep(4.0)
        assert seen == [True]
        return ran

    assert VirtualClock().run(main) == ["kept"]


def test_a_cancelled_lazy_timer_never_runs_nor_moves_the_clock() -> None:
    async def main() -> float:
        loop = asyncio.get_running_loop()
        assert isinstance(loop, VirtualEventLoop)
        ran: list[float] = []
        loop.call_lazy_at(loop.time() + 100.0, lambda: ran.append(loop.time())).cancel()
        await asyncio.sleep(1.0)
        assert ran == []
        return loop.time()

    assert VirtualClock().run(main) == 1.0


def test_a_select_timeout_is_bounded_as_asyncio_bounds_it() -> None:
    """The virtual loop's timeout to the next timer: ``min(max(0.0, t), 24 h)``."""
    from mentorguide.clock import _MAX_TIMEOUT, _bounded

    for t in [-1.0, -0.0, 0.0, 1e-300, 0.5, _MAX_TIMEOUT, _MAX_TIMEOUT * 2, float("inf")]:
        assert _bounded(t) == min(max(0.0, t), _MAX_TIMEOUT)
    assert _bounded(float("nan")) == 0.0 == min(max(0.0, float("nan")), _MAX_TIMEOUT)
