"""A real two-process tour over ROS 1 (``sim-robot --ros`` serving ``move_base`` +
``tour --backend ros``), in real time, on a two-exhibit tour with short scenarios."""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from collections.abc import Callable
from pathlib import Path

import pytest

from _support import MAIN, ROS_ENV, ros_marks
from mentorguide.trace import read_trace

from ..backends.conftest import RobotProcess, sim_robot_process  # noqa: F401
from .conftest import short_corpus


def _ros_ready() -> str | None:
    try:
        import move_base_msgs  # noqa: F401

        from mentorguide.backends.ros import check_master, import_rospy

        import_rospy()
        check_master(1.0)
    except Exception as exc:
        return f"ROS 1 with move_base messages and a roscore are needed: {exc}"
    return None


pytestmark = ros_marks(_ros_ready())


def test_a_two_process_tour_over_ros_with_move_base(
    tmp_path: Path,
    sim_robot_process: Callable[..., RobotProcess],  # noqa: F811
) -> None:
    ns = f"t{uuid.uuid4().hex[:8]}"
    corpus = short_corpus(tmp_path)
    sim_robot_process("--ros", "--robot", ns, "--tour", str(corpus / "tour.toml"), env=ROS_ENV)
    trace = tmp_path / "tour.jsonl"
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            MAIN,
            "tour",
            str(corpus),
            "--backend",
            "ros",
            "--robot",
            ns,
            "--quiet",
            "--trace",
            str(trace),
            "--operator",
            "1 pause",
            "--operator",
            "2.5 resume",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **ROS_ENV},
    )
    assert proc.returncode == 0, proc.stderr
    assert "summary: tour completed" in proc.stdout
    events = read_trace(trace)
    assert events[0]["event"] == "header" and events[0]["backend"] == "ros"
    outcomes = [(e["exhibit"], e["outcome"]) for e in events if e["event"] == "exhibit_done"]
    assert outcomes == [("first", "presented"), ("second", "presented")]
    (nav_done,) = [e for e in events if e["event"] == "nav_done"]
    assert nav_done["pose"] == pytest.approx([1.0, 0.0, 0.0])
    assert 0.9 <= nav_done["duration"] <= 4.0  # 1 m at the tour's 1 m/s (sim-robot --tour)
    assert [e["result"] for e in events if e["event"] == "operator"] == ["accepted", "accepted"]
    starts = [e for e in events if e["event"] == "start"]
    assert starts and not [e for e in events if e["event"] == "fail"]


def test_a_cut_move_over_ros_reads_the_pose_back_from_move_base(
    tmp_path: Path,
    sim_robot_process: Callable[..., RobotProcess],  # noqa: F811
) -> None:
    """Session 3: after a cancelled move_base goal the next bearings came from the pose
    before it; now from the goal's last feedback (its base_position)."""
    import asyncio

    from mentorguide.backends import open_backend
    from mentorguide.profile import load_profile

    from .test_tour_zenoh import _cut_move_checks

    ns = f"t{uuid.uuid4().hex[:8]}"
    corpus = short_corpus(tmp_path, third=True, base_speed=0.2)  # 1 m in 5 s from ~7 s
    sim_robot_process("--ros", "--robot", ns, "--tour", str(corpus / "tour.toml"), env=ROS_ENV)
    trace = tmp_path / "tour.jsonl"
    proc = subprocess.run(
        [
            *(sys.executable, "-c", MAIN, "tour", str(corpus), "--backend", "ros"),
            *("--robot", ns, "--quiet", "--trace", str(trace), "--operator", "9.8 skip"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **ROS_ENV},
    )
    assert proc.returncode == 0, proc.stderr

    async def robot_base() -> list[float]:
        async with open_backend("ros", load_profile("mentor1"), namespace=ns) as robot:
            state = await robot.state()  # type: ignore[attr-defined]
        return list(state["state"]["base"])

    _cut_move_checks(read_trace(trace), asyncio.run(robot_base()))
