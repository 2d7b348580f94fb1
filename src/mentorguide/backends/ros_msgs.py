"""MENTOR-1's ROS action types, generated at run time from the shipped ``.action`` files.

No catkin build: each ``ros_defs/mentorguide_msgs/action/<Type>.action`` is expanded
the way ``genaction`` does (``<Type>Action``, ``…ActionGoal``, ``…ActionResult``,
``…ActionFeedback``, ``…Goal``, ``…Result``, ``…Feedback``), concatenated with its
dependencies (``std_msgs/Header``, ``actionlib_msgs/GoalID``, ``GoalStatus``) and handed
to ``genpy.dynamic.generate_dynamic``. Both sides generate from the same text, so their
md5sums agree.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

__all__ = ["PACKAGE", "ActionTypes", "action_text", "action_types"]

PACKAGE = "mentorguide_msgs"
_SEP = "\n" + "=" * 80 + "\n"


@dataclass(frozen=True)
class ActionTypes:
    """The generated classes of one action type."""

    name: str
    action: Any
    goal: Any
    result: Any
    feedback: Any


def action_text(type_name: str) -> str:
    """The ``.action`` file shipped for ``type_name`` (e.g. ``MoveLimbsToPose``)."""
    ref = resources.files("mentorguide.backends").joinpath(
        "ros_defs", PACKAGE, "action", f"{type_name}.action"
    )
    return ref.read_text(encoding="utf-8")


def _core(full_text: str) -> str:
    return str(full_text).split(_SEP)[0]


@cache
def action_types(type_name: str) -> ActionTypes:
    """Generate (once per process) the classes of ``mentorguide_msgs/<type_name>``."""
    import actionlib_msgs.msg
    import genpy.dynamic
    import std_msgs.msg

    goal, result, feedback = re.split(r"^---[ \t]*$", action_text(type_name), flags=re.M)
    t = f"{PACKAGE}/{type_name}"
    deps = {
        f"{t}ActionGoal": f"std_msgs/Header header\nactionlib_msgs/GoalID goal_id\n{t}Goal goal\n",
        f"{t}ActionResult": (
            f"std_msgs/Header header\nactionlib_msgs/GoalStatus status\n{t}Result result\n"
        ),
        f"{t}ActionFeedback": (
            f"std_msgs/Header header\nactionlib_msgs/GoalStatus status\n{t}Feedback feedback\n"
        ),
        f"{t}Goal": goal.strip("\n") + "\n",
        f"{t}Result": result.strip("\n") + "\n",
        f"{t}Feedback": feedback.strip("\n") + "\n",
        "std_msgs/Header": _core(std_msgs.msg.Header._full_text),
        "actionlib_msgs/GoalStatus": _core(actionlib_msgs.msg.GoalStatus._full_text),
        "actionlib_msgs/GoalID": _core(actionlib_msgs.msg.GoalID._full_text),
    }
    core = (
        f"{t}ActionGoal action_goal\n{t}ActionResult action_result\n"
        f"{t}ActionFeedback action_feedback\n"
    )
    msg_cat = core + "".join(f"{_SEP}MSG: {name}\n{text}" for name, text in deps.items())
    classes = genpy.dynamic.generate_dynamic(f"{t}Action", msg_cat)
    return ActionTypes(
        name=type_name,
        action=classes[f"{t}Action"],
        goal=classes[f"{t}Goal"],
        result=classes[f"{t}Result"],
        feedback=classes[f"{t}Feedback"],
    )
