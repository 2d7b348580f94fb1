"""Round-trip latency of an action command and of a cancel, per backend (p50/p99).

Beside the in-process simulated robot (the reference) in the same run: Zenoh (a
``sim-robot --zenoh`` subprocess on loopback) and ROS 1 (``sim-robot --ros``, when
rospy and a master at ROS_MASTER_URI are there). A *command* is a zero-duration eye tint:
send → completion, so the number is pure middleware overhead. A *cancel* is the time
from ``task.cancel()`` on a running animation to ``perform`` having re-raised (the
robot confirmed the stop). Real time, real processes.

    python bench/bench_backends.py [--n 200]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import select
import socket
import statistics
import subprocess
import sys
import time
import uuid
from typing import Any

from mentorguide.backends import open_backend
from mentorguide.profile import Profile, load_profile
from mentorguide.protocols import Command

_MAIN = "import sys; from mentorguide.cli import main; sys.exit(main())"


def _start(*args: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-c", _MAIN, "sim-robot", *args],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "ROS_HOME": os.environ.get("ROS_HOME", "/tmp/mentorguide-ros")},
    )
    assert proc.stdout is not None
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        ready = select.select([proc.stdout], [], [], 0.2)[0]
        if ready and proc.stdout.readline().startswith("ready:"):
            return proc
    proc.kill()
    raise RuntimeError(f"sim-robot {args} did not start")


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


async def _measure(name: str, profile: Profile, n: int, **options: Any) -> dict[str, float]:
    async with open_backend(name, profile, **options) as robot:
        cmd_lat: list[float] = []
        for i in range(n):
            c = Command(f"p{i}", "eyes", "eyes", "warm" if i % 2 else "neutral", duration=0.0)
            t0 = time.perf_counter()
            await robot.perform(c, lambda f: None)
            cmd_lat.append(time.perf_counter() - t0)
        cancel_lat: list[float] = []
        for i in range(max(10, n // 5)):
            c = Command(f"c{i}", "head", "anim", "look_around", duration=2.4)
            task = asyncio.create_task(robot.perform(c, lambda f: None))
            await asyncio.sleep(0.03)
            t0 = time.perf_counter()
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
            cancel_lat.append(time.perf_counter() - t0)
    return {
        "cmd_p50": _pct(cmd_lat, 0.5),
        "cmd_p99": _pct(cmd_lat, 0.99),
        "cancel_p50": _pct(cancel_lat, 0.5),
        "cancel_p99": _pct(cancel_lat, 0.99),
        "cmd_mean": statistics.fmean(cmd_lat),
    }


async def main(n: int) -> None:
    profile = load_profile("mentor1")
    rows: dict[str, dict[str, float] | str] = {}
    rows["sim (in-process)"] = await _measure("sim", profile, n)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        ep = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    try:
        proc = _start("--zenoh", ep)
        try:
            rows["zenoh (loopback)"] = await _measure("zenoh", profile, n, endpoint=ep)
        finally:
            proc.terminate()
            proc.wait(10)
    except Exception as exc:
        rows["zenoh (loopback)"] = f"skipped: {exc}"
    try:
        from mentorguide.backends.ros import check_master

        check_master(1.0)
        ns = f"bench{uuid.uuid4().hex[:6]}"
        proc = _start("--ros", "--robot", ns)
        try:
            rows["ros 1 (loopback)"] = await _measure("ros", profile, n, namespace=ns)
        finally:
            proc.terminate()
            proc.wait(10)
    except Exception as exc:
        rows["ros 1 (loopback)"] = f"skipped: {exc}"

    ref = rows["sim (in-process)"]
    assert isinstance(ref, dict)
    print(
        f"{'backend':<18} {'cmd p50':>10} {'cmd p99':>10} {'cancel p50':>11} {'cancel p99':>11} {'cmd p50 / sim':>14}"
    )
    for name, r in rows.items():
        if isinstance(r, str):
            print(f"{name:<18} {r}")
            continue
        ratio = r["cmd_p50"] / ref["cmd_p50"] if ref["cmd_p50"] > 0 else float("nan")
        print(
            f"{name:<18} {r['cmd_p50'] * 1e3:>8.3f}ms {r['cmd_p99'] * 1e3:>8.3f}ms "
            f"{r['cancel_p50'] * 1e3:>9.3f}ms {r['cancel_p99'] * 1e3:>9.3f}ms {ratio:>13.0f}x"
        )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="commands per backend")
    asyncio.run(main(ap.parse_args().n))
