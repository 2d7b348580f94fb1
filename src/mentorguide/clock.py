"""One clock for real robots and for simulation.

Control code never calls ``time.*`` or ``asyncio.sleep`` directly for scheduling: it
asks a :class:`~mentorguide.protocols.Clock`. There is one implementation,
:class:`LoopClock`, which reads the running event loop's time. What makes time virtual
is the loop itself: :class:`VirtualEventLoop` keeps its own ``time()`` and, whenever
the loop would block waiting for its next timer, jumps straight to that timer instead
of sleeping. Because ``asyncio.sleep``, ``asyncio.timeout`` and ``call_later`` all use
``loop.time()``, *everything* (including deadlines derived from action durations)
runs in virtual time without a second code path. A 70-second scenario simulates in
milliseconds, and the same inputs give the same trace.

Real I/O still works on the virtual loop (file descriptors are polled without
blocking), but a virtual loop does not wait for other threads: when only a timer is
pending it jumps. Use :class:`RealClock` for anything that waits on real peers.

Between the two, :class:`ScaledEventLoop` runs time ``scale`` times faster than the
wall clock (``--time-scale 4``): it really waits, a quarter as long, so a person (or a
browser test) watches a tour at 4× while every timer keeps its order.
"""

from __future__ import annotations

import _signal  # type: ignore[import-not-found]
import asyncio
import heapq
import math
import selectors
import threading
import time
from asyncio.runners import _cancel_all_tasks  # type: ignore[attr-defined]
from collections import deque
from collections.abc import Awaitable, Callable, Coroutine
from contextvars import Context, copy_context
from typing import Any, TypeVar

__all__ = [
    "TICK",
    "LoopClock",
    "RealClock",
    "ScaledClock",
    "ScaledEventLoop",
    "VirtualClock",
    "VirtualEventLoop",
    "VirtualEventLoopPolicy",
    "sleep",
]

T = TypeVar("T")


_POLL_EVERY = 64
"""How many passes :class:`_JumpingSelector` skips its poll of the wake-up pipe alone."""


class _JumpingSelector(selectors.DefaultSelector):
    """A selector that never blocks on a timeout: it advances the loop's clock instead.

    With nothing registered but the loop's own wake-up pipe, it polls that pipe only
    every ``_POLL_EVERY``-th pass: callbacks from threads are queued without it, and a
    poll per timer was a tenth of a virtual-time run. Real file descriptors (a socket,
    a subprocess pipe) are polled on every pass. Before the clock moves, the loop's
    lazy timers due before the next real one are settled (see
    :meth:`VirtualEventLoop.call_lazy_at`).
    """

    def __init__(
        self,
        loop_time: Callable[[float], None],
        settle: Callable[[float | None], float | None] | None = None,
        lazy: list[Any] | None = None,
        make_pipe: Callable[[], bool] | None = None,
    ) -> None:
        super().__init__()
        self._advance = loop_time
        self._settle = settle
        self._skipped = 0
        self._lazy = lazy if lazy is not None else []  # the loop's lazy timers (settle's)
        self._make_pipe = make_pipe  # the loop's wake-up pipe, made at the first real wait

    def _block(self) -> list[tuple[selectors.SelectorKey, int]]:
        """Wait for I/O for real. When the loop's wake-up pipe is only made now, a pass
        with nothing first: what a thread queued before it is run then, and what a
        thread queues from now on wakes the pipe."""
        if self._make_pipe is not None and self._make_pipe():
            return []
        return super().select(None)

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        if timeout is None and not self._lazy:
            # Nothing scheduled: only I/O (e.g. another thread) can wake us. Block for real.
            return self._block()
        if len(self._fd_to_key) <= 1 and self._skipped < _POLL_EVERY:  # type: ignore[attr-defined]
            self._skipped += 1
            ready: list[tuple[selectors.SelectorKey, int]] = []
        else:
            self._skipped = 0
            ready = super().select(0)
        if ready:
            return ready
        settle = self._settle  # called from a local: a method lookup of it fails (generic)
        if self._lazy and settle is not None:
            timeout = settle(timeout)
            if timeout is None:
                return self._block()
        if timeout is not None and timeout > 0.0:
            advance = self._advance  # (see settle)
            advance(timeout)
        return ready


TICK = 2.0**-30
"""Virtual time runs on a grid of 2⁻³⁰ s (about 1 ns, asyncio's own clock resolution). Grid values add and subtract
exactly in floating point, so a run gives the same trace whatever moment it starts at
(a second scenario on the same loop included): ties between timers are real ties,
never decided by rounding noise."""


_HALF_EVEN = 1.5 * 2.0**52
"""``(x + _HALF_EVEN) - _HALF_EVEN`` is ``round(x)`` as a float, for ``|x|`` < 2⁵¹ (one
addition and one subtraction where ``round`` is a call; one per timer)."""
_GRID_SPAN = 2.0**51
_NEG_GRID_SPAN = -_GRID_SPAN
_PER_TICK = 2.0**30
"""``t * _PER_TICK`` is ``t / TICK`` exactly (a power of two), where a float product is
one specialized instruction and a quotient is not (one per timer)."""


def _on_grid(t: float) -> float:
    """The grid point nearest ``t`` (``round(t / TICK) * TICK``); ``t`` itself past the
    grid (about 1e299 s, or inf: a time never reached)."""
    x = t * _PER_TICK
    if _NEG_GRID_SPAN < x < _GRID_SPAN:
        return ((x + _HALF_EVEN) - _HALF_EVEN) * TICK
    try:
        return round(x) * TICK
    except OverflowError:
        return t


class _FifoTimerHandle(asyncio.TimerHandle):
    """A timer ordered by (due time, order of scheduling)."""

    __slots__ = ("_seq",)  # set by VirtualEventLoop._timer (no __init__: one frame less)
    # asyncio's fields, as Handle.__init__ and TimerHandle.__init__ set them
    _args: Any
    _callback: Callable[..., object] | None
    _cancelled: bool
    _context: Context
    _loop: Any
    _repr: str | None
    _scheduled: bool
    _seq: int
    _source_traceback: Any
    _when: float

    def cancel(self) -> None:
        """``TimerHandle.cancel`` in one frame outside debug mode (its three calls: every
        action's deadline is cancelled when the action ends)."""
        if self._cancelled:
            return
        loop = self._loop
        if loop._debug:
            super().cancel()
            return
        if self._scheduled:  # BaseEventLoop._timer_handle_cancelled
            loop._timer_cancelled_count += 1
        self._cancelled = True
        self._callback = None
        self._args = None

    def __lt__(self, other: object) -> bool:
        # every timer of a VirtualEventLoop is one of these (call_later goes through
        # call_at); a heap push or pop compares log n of them, so no tuples here
        when = self._when
        other_when: float = other._when  # type: ignore[attr-defined]
        if when != other_when:
            return when < other_when
        return self._seq < other._seq  # type: ignore[attr-defined, no-any-return]

    def __gt__(self, other: object) -> bool:
        # what ``timer < lazy_step`` calls (a subclass's reflected method goes first):
        # TimerHandle's would compare the due times only
        when = self._when
        other_when: float = other._when  # type: ignore[attr-defined]
        if when != other_when:
            return when > other_when
        return self._seq > other._seq  # type: ignore[attr-defined, no-any-return]


class LazyStep(_FifoTimerHandle):
    """A lazy timer that is its own wake-up (:meth:`VirtualEventLoop.call_lazy_step_at`):
    when it fires it is queued again, now as the step, where a wake-up's timer queues a
    new handle; one handle, one cancel, for both."""

    __slots__ = ("_woken",)
    _woken: bool

    def _run(self) -> None:
        if self._woken:
            _run_handle(self)
        else:  # the wake-up: queued at the back, as call_soon would queue the step
            self._woken = True
            self._loop._ready.append(self)

    def woken(self) -> bool:
        """The timer fired: the step is queued (a cancel now stops the step)."""
        return self._woken


_context_run = Context.run
"""``Context.run`` unbound: ``ctx.run(f, *args)`` makes a bound method a call (star-args)."""


def _run_handle(handle: Any) -> None:
    """``Handle._run`` (an error goes to the loop's exception handler, as there)."""
    try:
        _context_run(handle._context, handle._callback, *handle._args)
    except (SystemExit, KeyboardInterrupt):
        raise
    except BaseException as exc:
        _report(handle, exc)


def _report(handle: Any, exc: BaseException) -> None:
    from asyncio import format_helpers

    cb = format_helpers._format_callback_source(handle._callback, handle._args)
    context: dict[str, Any] = {
        "message": f"Exception in callback {cb}",
        "exception": exc,
        "handle": handle,
    }
    if handle._source_traceback:
        context["source_traceback"] = handle._source_traceback
    handle._loop.call_exception_handler(context)


_MAX_TIMEOUT = 24 * 3600.0
"""asyncio's longest select timeout (``base_events.MAXIMUM_SELECT_TIMEOUT``)."""


def _bounded(timeout: float) -> float:
    """``min(max(0.0, timeout), _MAX_TIMEOUT)``, as asyncio bounds a select's timeout,
    without the two builtin calls (each costs more than this frame; one a loop pass)."""
    if timeout > 0.0:
        return timeout if timeout < _MAX_TIMEOUT else _MAX_TIMEOUT
    return 0.0


_Handle = asyncio.Handle
_new_handle = _Handle.__new__

_H = TypeVar("_H", bound=asyncio.Handle)


def _filled(
    handle: _H, callback: Callable[..., object], args: tuple[Any, ...], loop: Any, context: Any
) -> _H:
    """``handle`` with the fields ``Handle.__init__`` sets outside debug mode (no frames)."""
    handle._callback = callback  # type: ignore[attr-defined]
    handle._args = args
    handle._cancelled = False
    handle._loop = loop  # type: ignore[attr-defined]
    handle._source_traceback = None  # type: ignore[attr-defined]
    handle._repr = None  # type: ignore[attr-defined]
    handle._context = copy_context() if context is None else context  # type: ignore[attr-defined]
    return handle


class VirtualEventLoop(asyncio.SelectorEventLoop):
    """An asyncio loop whose ``time()`` is virtual and jumps to the next timer."""

    # BaseEventLoop's fields this loop reads (set by its __init__)
    _asyncgens: Any
    _clock_resolution: float
    _current_handle: asyncio.Handle | None
    _debug: bool
    _default_executor: Any
    _ready: deque[Any]
    _ssock: Any
    _csock: Any
    _stopping: bool
    _timer_cancelled_count: int

    def __init__(self, start: float = 0.0) -> None:
        self._virtual_now = _on_grid(start)
        self._timer_count = 0
        # the timers as (due, order of scheduling, timer): a heap of tuples compares in C
        # (asyncio's _scheduled, a heap of the handles, stays empty)
        self._timers: list[tuple[float, int, _FifoTimerHandle]] = []
        self._lazy: list[tuple[float, int, _FifoTimerHandle]] = []
        # held as the loop's _selector only, which close() drops: no cycle outlives the loop
        selector = _JumpingSelector(self._advance, self._settle_lazy, self._lazy, self._wake_pipe)
        super().__init__(selector)

    def _make_self_pipe(self) -> None:
        """No wake-up pipe yet (:meth:`_wake_pipe` makes it): a virtual loop waits for
        real only on other threads or I/O, and most never do (a socket pair and its
        registration were a third of building a loop)."""
        self._ssock = self._csock = None

    def _wake_pipe(self) -> bool:
        """Make the wake-up pipe (``call_soon_threadsafe`` writes to it); True when it
        is made now."""
        if self._ssock is not None:
            return False
        super()._make_self_pipe()  # type: ignore[misc]
        return True

    def _close_self_pipe(self) -> None:
        if self._ssock is not None:
            super()._close_self_pipe()  # type: ignore[misc]

    def add_signal_handler(  # type: ignore[override]
        self, sig: int, callback: Callable[..., object], *args: Any
    ) -> None:
        self._wake_pipe()  # a signal wakes the loop through the pipe
        super().add_signal_handler(sig, callback, *args)

    def _advance(self, seconds: float) -> None:
        self._virtual_now = _on_grid(self._virtual_now + seconds)

    def time(self) -> float:
        return self._virtual_now

    def call_at(  # type: ignore[override]
        self, when: float, callback: Callable[..., object], *args: Any, context: Any = None
    ) -> asyncio.TimerHandle:
        """``BaseEventLoop.call_at`` on the grid, with ties in the order of scheduling.

        The nearest grid point: at most half a tick early, as asyncio itself fires timers
        up to one clock resolution early. On the grid, timers due at the same instant
        are real ties (two agents' defaults, say); asyncio's heap would order them by
        its shape, which every unrelated timer changes, so they run first-scheduled
        first, and a trace does not depend on how many other timers exist.
        """
        if when is None:
            raise TypeError("when cannot be None")
        if self._closed:  # type: ignore[attr-defined]
            raise RuntimeError("Event loop is closed")  # as _check_closed, without its call
        if self._debug:
            self._check_thread()  # type: ignore[attr-defined]
            self._check_callback(callback, "call_at")  # type: ignore[attr-defined]
        due = _on_grid(when)
        timer: _FifoTimerHandle = self._timer(due, callback, args, context)
        heapq.heappush(self._timers, (due, self._timer_count, timer))
        timer._scheduled = True
        return timer

    def _timer(
        self,
        due: float,
        callback: Callable[..., object],
        args: tuple[Any, ...],
        context: Any,
        kind: type[_FifoTimerHandle] = _FifoTimerHandle,
    ) -> Any:
        """A timer of ``kind`` due at ``due``, numbered in the order of scheduling.

        Outside debug mode its fields are set here, as ``TimerHandle.__init__`` sets
        them, without its two Python frames (a timer per robot tick, word and deadline).
        """
        if self._debug:
            timer = kind(due, callback, args, self, context)
            if timer._source_traceback:
                del timer._source_traceback[-1]
        else:
            timer = _filled(_new_handle(kind), callback, args, self, context)
            timer._when = due
            timer._scheduled = False
        self._timer_count += 1
        timer._seq = self._timer_count
        return timer

    def _call_soon(
        self, callback: Callable[..., object], args: tuple[Any, ...], context: Any
    ) -> asyncio.Handle:
        """``BaseEventLoop._call_soon`` with the handle's fields set here outside debug
        mode (every queued step comes here)."""
        if self._debug:
            return super()._call_soon(callback, args, context)  # type: ignore[misc, no-any-return]
        handle = _filled(_new_handle(asyncio.Handle), callback, args, self, context)
        self._ready.append(handle)
        return handle

    def call_soon(  # type: ignore[override]
        self, callback: Callable[..., object], *args: Any, context: Any = None
    ) -> asyncio.Handle:
        """``BaseEventLoop.call_soon`` without its two further calls outside debug mode
        (a future's callbacks, a task's steps come here)."""
        if self._debug:
            return super().call_soon(callback, *args, context=context)
        if self._closed:  # type: ignore[attr-defined]
            raise RuntimeError("Event loop is closed")
        handle = _filled(_new_handle(_Handle), callback, args, self, context)
        self._ready.append(handle)
        return handle

    def call_later(  # type: ignore[override]
        self, delay: float, callback: Callable[..., object], *args: Any, context: Any = None
    ) -> asyncio.TimerHandle:
        """``BaseEventLoop.call_later`` without its extra calls (every sleep comes here)."""
        if delay is None:
            raise TypeError("delay must not be None")
        return self.call_at(self._virtual_now + delay, callback, *args, context=context)

    def call_lazy_at(
        self, when: float, callback: Callable[..., object], *args: Any
    ) -> asyncio.TimerHandle:
        """``call_at(when, callback, *args)`` for a wake-up: a callback that only queues
        steps (``call_soon``), as the timer of a task's ``asyncio.sleep`` does.

        It is ordered exactly as that timer (it takes its place in the order of
        scheduling now). When its instant comes with nothing else due then (no other
        timer, no callback queued), the loop runs the wake-ups due and then the steps
        they queued right there, in the order the two loop passes would have run them,
        without those passes (each costs more than a tick of the simulated robot or a
        recorded word). Anything else due at that instant and it runs as the timer it
        is. ``cancel()`` the returned handle as any timer's.
        """
        due = _on_grid(when)
        timer = self._timer(due, callback, args, None)
        heapq.heappush(self._lazy, (due, self._timer_count, timer))
        return timer  # type: ignore[no-any-return]

    def call_lazy_step_at(
        self, when: float, step: Callable[[], object], again: asyncio.Handle | None = None
    ) -> LazyStep:
        """``call_lazy_at(when, call_soon, step)`` in one handle (the robot's ticks, the
        recorded words): when the timer fires, the handle itself is queued as the step
        where that wake-up would queue a new handle. ``cancel()`` stops the timer, or
        the step once queued (:meth:`LazyStep.woken` says which).

        ``again``: the handle whose step is running now; when it is one of these, it is
        scheduled once more (now for ``step``, in its context) instead of a new one
        being built.
        """
        due = _on_grid(when)
        timer: LazyStep
        if type(again) is LazyStep and again._woken and not again._cancelled:
            timer = again  # spent: its step is the one running
            timer._callback = step
            timer._when = due
            self._timer_count = seq = self._timer_count + 1
            timer._seq = seq
        else:
            timer = self._timer(due, step, (), None, LazyStep)
            seq = self._timer_count
        timer._woken = False
        heapq.heappush(self._lazy, (due, seq, timer))
        return timer

    def lone_step_due(self, when: float) -> float | None:
        """The grid time a lazy step at ``when`` would be due at, if it would run alone
        there right after the running callback (a later instant, nothing queued, the loop
        not stopping, no other timer due before it + the clock resolution); else ``None``.
        The step's work may then be done now, as it would be done then: nothing else
        runs in between (only I/O is not polled, as between lazy steps run alone)."""
        due = _on_grid(when)
        if self._ready or self._stopping or due <= self._virtual_now:
            return None
        end = due + self._clock_resolution
        timers, lazy = self._timers, self._lazy
        if (timers and timers[0][0] < end) or (lazy and lazy[0][0] < end):
            return None
        return due

    def call_soon_step(self, step: Callable[[], object]) -> asyncio.Handle:
        """``call_soon(step)``, queued as a lazy step already woken: when ``step`` goes on
        with :meth:`call_lazy_step_at` (``again``: this handle), its handle is the one
        scheduled (the simulated robot's first step of a motion, then its ticks)."""
        if self._debug:
            return self.call_soon(step)
        if self._closed:  # type: ignore[attr-defined]
            raise RuntimeError("Event loop is closed")
        timer: LazyStep = self._timer(self._virtual_now, step, (), None, LazyStep)
        timer._woken = True
        self._ready.append(timer)
        return timer

    def _run_once(self) -> None:
        """``BaseEventLoop._run_once`` on this loop's heap of timers, with the queued
        handles run here (:meth:`_run_ready`) and the clock read without calls."""
        timers = self._timers
        count = len(timers)
        if count > 100 and self._timer_cancelled_count / count > 0.5:
            # asyncio's thresholds: rebuild the heap when most timers are cancelled
            kept = []
            for entry in timers:
                if entry[2]._cancelled:
                    entry[2]._scheduled = False
                else:
                    kept.append(entry)
            heapq.heapify(kept)
            timers[:] = kept
            self._timer_cancelled_count = 0
        elif timers and timers[0][2]._cancelled:
            self._drop_cancelled(timers)
        ready = self._ready
        timeout: float | None = None
        if ready or self._stopping:
            timeout = 0
        elif timers:
            timeout = _bounded(timers[0][0] - self._virtual_now)
        events = self._selector.select(timeout)  # type: ignore[attr-defined]
        if events:  # most passes poll nothing (see _JumpingSelector)
            self._process_events(events)  # type: ignore[attr-defined]
        end = self._virtual_now + self._clock_resolution
        pop = heapq.heappop
        while timers:
            if timers[0][0] >= end:
                break
            timer = pop(timers)[2]
            timer._scheduled = False
            ready.append(timer)
        if self._debug:
            self._run_ready_debug(ready)
        else:
            self._run_ready(ready)

    def _drop_cancelled(self, timers: list[tuple[float, int, _FifoTimerHandle]]) -> None:
        """Cancelled timers off the head of the heap, as each pass of asyncio's drops them."""
        while timers and timers[0][2]._cancelled:
            self._timer_cancelled_count -= 1
            heapq.heappop(timers)[2]._scheduled = False

    def _run_ready(self, ready: Any) -> None:
        """Run the handles queued now (not those they queue), as a pass of asyncio's
        does: ``Handle._run`` without its frame, a lazy step woken in its place."""
        for _ in range(len(ready)):
            handle = ready.popleft()
            if handle._cancelled:
                continue
            kind = type(handle)
            if kind is LazyStep:
                if not handle._woken:
                    handle._woken = True
                    ready.append(handle)
                    continue
            elif kind is not _Handle and kind is not _FifoTimerHandle:
                handle._run()  # a handle of another kind: its own _run
                continue
            try:
                if kind is LazyStep:  # no arguments; its own line: its loads see one class
                    handle._context.run(handle._callback)
                else:
                    _context_run(handle._context, handle._callback, *handle._args)
            except (SystemExit, KeyboardInterrupt):
                raise
            except BaseException as exc:
                _report(handle, exc)
        handle = None  # no cycle kept through the last handle

    def _run_ready_debug(self, ready: Any) -> None:
        """:meth:`_run_ready` in debug mode, as asyncio's pass runs them there (the
        current handle kept, slow callbacks logged)."""
        from asyncio.base_events import _format_handle  # type: ignore[attr-defined]
        from asyncio.log import logger

        for _ in range(len(ready)):
            handle = ready.popleft()
            if handle._cancelled:
                continue
            try:
                self._current_handle = handle
                t0 = self.time()
                handle._run()
                dt = self.time() - t0
                if dt >= self.slow_callback_duration:
                    logger.warning("Executing %s took %.3f seconds", _format_handle(handle), dt)
            finally:
                self._current_handle = None
        handle = None

    def _has_work(self) -> bool:
        """A callback queued or a timer (maybe cancelled) scheduled."""
        return bool(self._ready or self._timers or self._lazy)

    def close(self) -> None:
        super().close()
        self._timers.clear()
        self._lazy.clear()

    def _settle_lazy(self, timeout: float | None) -> float | None:
        """Before the clock moves (``timeout`` > 0), or before the due timers run
        (``timeout`` 0): run the batches of lazy timers due alone, with their steps, at
        their instant; move the lazy timers of the next other batch into the real ones.
        Returns the timeout to the next real timer (0: callbacks are queued now)."""
        lazy = self._lazy
        ready = self._ready
        timers = self._timers
        resolution: float = self._clock_resolution
        pop = heapq.heappop
        now_only = timeout == 0  # once, not per batch (a float against 0 is a generic compare)
        while lazy:
            first, _, timer = lazy[0]
            if timer._cancelled:
                pop(lazy)
                continue
            if timers and timers[0][2]._cancelled:
                self._drop_cancelled(timers)  # a cancelled timer is no instant of its own
            real: float = timers[0][0] if timers else math.inf
            # the batch the loop pops next: what is due before its instant + resolution
            at = self._virtual_now if now_only else (first if first < real else real)
            end = at + resolution
            if first >= end:
                break
            if now_only or real < end or self._stopping:
                while lazy and lazy[0][0] < end:  # they run as the timers they are
                    entry = pop(lazy)
                    timer = entry[2]
                    if not timer._cancelled:
                        heapq.heappush(timers, entry)
                        timer._scheduled = True
                break
            # only lazy timers due in this batch: the loop's two passes, here
            self._virtual_now = at
            pop(lazy)
            if type(timer) is LazyStep and not (lazy and lazy[0][0] < end):
                # alone in its batch (most often): woken, then run as the second pass would
                timer._woken = True
                try:
                    timer._context.run(timer._callback)  # type: ignore[arg-type]
                except (SystemExit, KeyboardInterrupt):
                    raise
                except BaseException as exc:
                    _report(timer, exc)
                if ready or self._stopping:
                    now_only = True  # the next pass runs them (lazy timers due now join it)
                continue
            while True:  # the wake-ups in order (a lazy step's: itself queued), then the steps
                if not timer._cancelled:
                    if type(timer) is LazyStep:
                        timer._woken = True
                        ready.append(timer)
                    else:
                        _run_handle(timer)
                if not (lazy and lazy[0][0] < end):
                    break
                timer = pop(lazy)[2]
            self._run_ready(ready)
            if ready or self._stopping:
                now_only = True  # the next pass runs them (lazy timers due now join it)
        if now_only:
            return 0
        if not timers:
            return None
        return _bounded(timers[0][0] - self._virtual_now)


class _ScalingSelector(selectors.DefaultSelector):
    """A selector that waits ``timeout / scale`` real seconds for a loop-time timeout."""

    def __init__(self, scale: float) -> None:
        super().__init__()
        self._scale = scale

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        if timeout is not None:
            timeout = max(0.0, timeout / self._scale)
        return super().select(timeout)


class ScaledEventLoop(asyncio.SelectorEventLoop):
    """An asyncio loop whose ``time()`` runs ``scale`` times as fast as the wall clock.

    Unlike the virtual loop it really waits (for ``1/scale`` of each interval), so other
    threads, a browser and a person keep up; ``scale=1`` is real time.
    """

    def __init__(self, scale: float) -> None:
        if not (scale > 0 and math.isfinite(scale)):
            raise ValueError(f"ScaledEventLoop: scale must be a number > 0 (got {scale})")
        self.scale = scale
        self._wall0 = time.monotonic()
        super().__init__(_ScalingSelector(scale))

    def time(self) -> float:
        return (time.monotonic() - self._wall0) * self.scale


class VirtualEventLoopPolicy(asyncio.DefaultEventLoopPolicy):
    """Event loop policy for pytest-asyncio and ``asyncio.run`` with virtual time."""

    def new_event_loop(self) -> asyncio.AbstractEventLoop:
        return VirtualEventLoop()


class LoopClock:
    """Seconds since this clock was started, read from the running event loop.

    The same class serves real and virtual time; the loop decides which it is.
    """

    def __init__(self) -> None:
        self._origin: float | None = None
        self._time: Callable[[], float] | None = None  # the started loop's time()
        self._virtual: VirtualEventLoop | None = None  # that loop, when it is virtual

    def _read(self, loop: asyncio.AbstractEventLoop) -> None:
        self._time = loop.time
        self._virtual = loop if type(loop) is VirtualEventLoop else None

    def _loop_time(self) -> float:
        return asyncio.get_running_loop().time()

    def start(self) -> None:
        """Set t = 0 to the loop's present moment (called at scenario start).

        The clock keeps the running loop's ``time`` from here on: ``now()`` is read for
        every trace event and decision: on a virtual loop its time is read without a
        call, else one bound-method call is what it costs.
        """
        self._read(asyncio.get_running_loop())
        assert self._time is not None
        self._origin = self._time()

    def peek(self) -> float:
        """:meth:`now` read from any thread (a console server's); 0 before the start."""
        loop_time, origin = self._time, self._origin
        if loop_time is None or origin is None:
            return 0.0
        return loop_time() - origin

    @property
    def is_virtual(self) -> bool:
        return isinstance(asyncio.get_running_loop(), VirtualEventLoop)

    def now(self) -> float:
        """Seconds since :meth:`start` (starts itself on first use)."""
        virtual = self._virtual
        if virtual is not None:
            return virtual._virtual_now - self._origin  # type: ignore[operator]
        time = self._time
        if time is None:
            self.start()
            time = self._time
            assert time is not None
        return time() - self._origin  # type: ignore[operator]

    def wall_origin(self) -> float | None:
        """Unix time at which :meth:`now` was 0 on a real loop (``None`` in virtual time).

        A label for recordings (a trace header's ``started``, so an export lines up with
        a camera's video), never a time to act on.
        """
        if self.is_virtual:
            return None
        return time.time() - self.now()

    def to_loop_time(self, t: float) -> float:
        if self._origin is None:
            self.start()
        assert self._origin is not None
        return self._origin + t

    async def sleep(self, seconds: float) -> None:
        await sleep(max(0.0, seconds))

    async def sleep_until(self, t: float) -> None:
        """Sleep until clock time ``t``; returns at once if it has passed."""
        delay = t - self.now()
        if delay > 0.0:
            await sleep(delay)

    def call_at(self, t: float, callback: Callable[[], object]) -> asyncio.TimerHandle:
        """Schedule ``callback`` at clock time ``t`` (a loop timer, cancellable)."""
        loop = asyncio.get_running_loop()
        return loop.call_at(self.to_loop_time(t), callback)


class RealClock(LoopClock):
    """Wall-clock time: runs coroutines on a standard asyncio loop."""

    virtual = False

    def run(self, main: Coroutine[Any, Any, T] | Callable[[], Awaitable[T]]) -> T:
        return asyncio.run(_as_coro(main, self))


class VirtualClock(LoopClock):
    """Virtual time: runs coroutines on a :class:`VirtualEventLoop`.

    ``VirtualClock().run(main())`` executes ``main`` with time jumping from timer to
    timer, deterministically.
    """

    virtual = True

    def run(self, main: Coroutine[Any, Any, T] | Callable[[], Awaitable[T]]) -> T:
        return _run_virtual(_as_coro(main, self))


class ScaledClock(LoopClock):
    """Time ``scale`` times faster than the wall clock (a :class:`ScaledEventLoop`).

    For watching a simulated run faster than life (the simulated robot and the speech
    timing model follow; a real robot or real audio would not).
    """

    virtual = False

    def __init__(self, scale: float) -> None:
        super().__init__()
        if not (scale > 0 and math.isfinite(scale)):
            raise ValueError(f"ScaledClock: scale must be a number > 0 (got {scale})")
        self.scale = scale

    def run(self, main: Coroutine[Any, Any, T] | Callable[[], Awaitable[T]]) -> T:
        with asyncio.Runner(loop_factory=lambda: ScaledEventLoop(self.scale)) as runner:
            return runner.run(_as_coro(main, self))


def _run_virtual(main: Coroutine[Any, Any, T]) -> T:
    """``asyncio.Runner(loop_factory=VirtualEventLoop).run(main)`` and its close, less
    what has nothing to do: async generators and the default executor are shut down
    only when there are any (or callbacks or timers left, which those steps' loop
    passes would run), and Ctrl-C's handler is set through ``_signal``, which
    ``signal`` wraps in enum conversions (half the Runner's cost: 0.32 M of a 0.65 M
    run of nothing, which a 70 s play pays too).
    """
    if asyncio._get_running_loop() is not None:
        raise RuntimeError("Runner.run() cannot be called from a running event loop")
    loop = VirtualEventLoop()
    try:
        task = loop.create_task(main, context=copy_context())
        interrupts = 0

        def on_sigint(signum: int, frame: object) -> None:  # Runner._on_sigint
            nonlocal interrupts
            interrupts += 1
            if interrupts == 1 and not task.done():
                task.cancel()
                loop.call_soon_threadsafe(lambda: None)  # wake a loop blocked in select()
                return
            raise KeyboardInterrupt()

        handler: Callable[[int, object], None] | None = None
        if (
            threading.current_thread() is threading.main_thread()
            and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler
        ):
            try:
                _signal.signal(_signal.SIGINT, on_sigint)
                handler = on_sigint
            except ValueError:  # an interpreter without signals (as Runner.run)
                pass
        try:
            return loop.run_until_complete(task)
        except asyncio.CancelledError:
            if interrupts > 0 and task.uncancel() == 0:
                raise KeyboardInterrupt()  # noqa: B904 (as Runner.run raises it)
            raise
        finally:
            if handler is not None and _signal.getsignal(_signal.SIGINT) is handler:
                _signal.signal(_signal.SIGINT, _signal.default_int_handler)
    finally:
        try:  # Runner.close (each step's passes also run what is left queued or due)
            _cancel_all_tasks(loop)
            if loop._asyncgens or loop._has_work():
                loop.run_until_complete(loop.shutdown_asyncgens())
            if loop._default_executor is not None or loop._has_work():
                loop.run_until_complete(loop.shutdown_default_executor())
        finally:
            loop.close()


async def sleep(delay: float) -> None:
    """``asyncio.sleep(delay)``, whose timer is a lazy one on a :class:`VirtualEventLoop`
    (:meth:`VirtualEventLoop.call_lazy_at`): the same wake-up, in the same order."""
    loop = asyncio.get_running_loop()
    if delay <= 0 or type(loop) is not VirtualEventLoop:
        await asyncio.sleep(delay)
        return
    future: asyncio.Future[None] = loop.create_future()
    timer = loop.call_lazy_at(loop._virtual_now + delay, _wake, future)
    try:
        await future
    finally:
        timer.cancel()


def _wake(future: asyncio.Future[None]) -> None:
    if not future.cancelled():
        future.set_result(None)


async def _as_coro(
    main: Coroutine[Any, Any, T] | Callable[[], Awaitable[T]], clock: LoopClock | None = None
) -> T:
    if clock is not None and clock._time is not None:
        # A clock started in an earlier run reads this run's loop from now on (its
        # origin stays: times go on from where that run left them).
        clock._read(asyncio.get_running_loop())
    if callable(main):
        return await main()
    return await main
