"""The ROS 1 backend, robot side: the simulated robot behind MENTOR-1's action servers.

:class:`RosRobotServer` starts one ``actionlib.ActionServer`` per action of
:mod:`mentorguide.backends.conversions.ros` (several goals at once, one per agent) and
the speech action ``/sol``. Each goal becomes ``SimRobot.perform`` in an asyncio task:
feedback is published as it progresses, and the goal ends succeeded, aborted (with the
robot's message) or preempted when the controller cancels it. The body and command
log are published as JSON on the latched topic ``mentorguide/state`` after every goal.

rospy calls back on its own threads; each callback only hands its work to the loop.
Used by ``mentorguide sim-robot --ros``; it runs in real time.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import Awaitable
from typing import Any

from mentorguide.backends._bridge import LoopBridge
from mentorguide.backends.conversions.ros import (
    ACTION_TYPES,
    MOVE_BASE,
    from_goal,
    from_move_base_goal,
    from_sol_text,
    to_move_base_feedback,
    to_sol_feedback,
)
from mentorguide.backends.ros import (
    _fields,
    _fill,
    _msg_dict,
    _ns,
    check_master,
    dead_nodes,
    ensure_node,
    import_rospy,
    master_uri,
)
from mentorguide.backends.ros_msgs import action_types
from mentorguide.backends.sim import SimRobot
from mentorguide.protocols import Command, SpeechEngine, SpeechEvent

__all__ = ["RosRobotServer"]


class RosRobotServer:
    """Serves ``robot`` (and ``speech`` on ``/sol``) as ROS actions until closed.

    One owner at a time (SPEC §12): the node of the first goal owns the robot (actionlib
    goal ids name their node); goals from any other node are rejected with a text naming
    the owner. The owner is published in the latched state (``"owner"``), so a new
    controller is refused at connect; the claim ends when the owner node stops answering
    its pings (every 0.5 s, it exited or died).
    """

    def __init__(
        self,
        robot: SimRobot,
        speech: SpeechEngine | None = None,
        *,
        namespace: str | None = None,
        allow_remote: bool = False,
    ) -> None:
        self.robot = robot
        self.allow_remote = allow_remote
        self.speech = speech
        self.namespace = _ns(namespace or "")
        self.master_uri = master_uri()
        self._servers: dict[str, Any] = {}
        self._tasks: dict[str, asyncio.Task[None]] = {}
        self._bridge: LoopBridge | None = None
        self._state_pub: Any = None
        self._watchdog: asyncio.Task[None] | None = None
        self.owner: str | None = None
        """The controller node that owns the robot now (None: free)."""
        pose = robot.profile.tags.get("pose")
        self._nominal_pose = float(pose.duration) if pose is not None and pose.duration else 1.0

    async def start(self) -> None:
        import actionlib
        from std_msgs.msg import String

        import_rospy()
        rospy = import_rospy()
        await asyncio.to_thread(check_master, 2.0)
        ensure_node("mentorguide_sim_robot", allow_remote=self.allow_remote)
        self._bridge = LoopBridge()
        self._state_pub = rospy.Publisher(
            self.namespace + "mentorguide/state", String, queue_size=1, latch=True
        )
        for action, type_name in ACTION_TYPES.items():
            server = actionlib.ActionServer(
                self.namespace + action,
                action_types(type_name).action,
                goal_cb=lambda gh, action=action: self._post(self._on_goal, action, gh),
                cancel_cb=lambda gh: self._post(self._on_cancel, gh.get_goal_id().id),
                auto_start=False,
            )
            server.start()
            self._servers[action] = server
        self._serve_move_base(actionlib)
        self._publish_state()
        self._watchdog = asyncio.create_task(self._watch_controllers(), name="controller watchdog")

    async def _watch_controllers(self, period: float = 0.5) -> None:
        """Safety: cancel the goals of a controller node that died (goal ids name it), and
        end the claim of an owner that no longer answers."""
        while True:
            await asyncio.sleep(period)
            owners = {gid: node for gid in self._tasks if (node := _goal_node(gid)) is not None}
            nodes = set(owners.values()) | ({self.owner} if self.owner is not None else set())
            if not nodes:
                continue
            dead = await asyncio.to_thread(dead_nodes, nodes)
            for gid, node in owners.items():
                if node in dead:
                    self._on_cancel(gid)
            if self.owner is not None and self.owner in dead:
                self.owner = None
                self._publish_state()

    def refusal(self, goal_id: str) -> str | None:
        """Why a goal is refused (None: its node owns the robot, or takes it now)."""
        node = _goal_node(goal_id)
        if node is None:
            return None  # a goal id that names no node (not actionlib's): not ours to judge
        if self.owner is None:
            self.owner = node
            self._publish_state()
            return None
        if node == self.owner:
            return None
        return (
            f"robot {self.namespace or '/'} is driven by controller node {self.owner}; one "
            f"controller at a time (SPEC §12): {node} is refused until that node exits"
        )

    async def aclose(self) -> None:
        if self._watchdog is not None:
            self._watchdog.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._watchdog
        tasks = list(self._tasks.values())
        for task in tasks:
            task.cancel()
        if tasks:
            await asyncio.gather(*tasks, return_exceptions=True)
        for server in self._servers.values():  # stop status timers before the topics close
            timer = getattr(server, "status_timer", None)
            if timer is not None:
                with contextlib.suppress(Exception):
                    timer.shutdown()
        self._servers.clear()
        rospy = import_rospy()
        with contextlib.suppress(Exception):
            rospy.signal_shutdown("mentorguide sim-robot stopped")

    async def __aenter__(self) -> RosRobotServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def _post(self, fn: Any, *args: Any) -> None:
        assert self._bridge is not None
        self._bridge.call(fn, *args)

    # ------------------------------------------------------------------ goals

    def _on_goal(self, action: str, gh: Any) -> None:
        goal_id = str(gh.get_goal_id().id)
        refused = self.refusal(goal_id)
        if refused is not None:
            types = action_types(ACTION_TYPES[action])
            with contextlib.suppress(Exception):
                gh.set_rejected(types.result(success=False, message=refused), text=refused[:200])
            return
        gh.set_accepted()
        runner = self._run_speech(gh) if action == "sol" else self._run_goal(action, gh, goal_id)
        task = asyncio.create_task(runner, name=f"{action} {goal_id}")
        task.add_done_callback(lambda t: self._goal_done(t, action, gh, goal_id))
        self._tasks[goal_id] = task

    def _goal_done(self, task: asyncio.Task[None], action: str, gh: Any, goal_id: str) -> None:
        """A goal cancelled before its task ran was never answered: answer for it."""
        if self._tasks.get(goal_id) is task:
            del self._tasks[goal_id]
        if task.cancelled():  # the runners themselves never end cancelled
            types = action_types(ACTION_TYPES[action])
            with contextlib.suppress(Exception):
                gh.set_canceled(types.result(success=False, message="cancelled"))
            self._publish_state()

    # ------------------------------------------------------------------ move_base

    def _serve_move_base(self, actionlib: Any) -> None:
        """The standard navigation action (SPEC §10), served by the simulated base."""
        try:
            from move_base_msgs.msg import MoveBaseAction
        except ImportError:  # Debian python3-move-base-msgs missing: no navigation
            return
        server = actionlib.ActionServer(
            self.namespace + MOVE_BASE,
            MoveBaseAction,
            goal_cb=lambda gh: self._post(self._on_move_base, gh),
            cancel_cb=lambda gh: self._post(self._on_cancel, gh.get_goal_id().id),
            auto_start=False,
        )
        server.start()
        self._servers[MOVE_BASE] = server

    def _on_move_base(self, gh: Any) -> None:
        goal_id = str(gh.get_goal_id().id)
        refused = self.refusal(goal_id)
        if refused is not None:
            from move_base_msgs.msg import MoveBaseResult

            with contextlib.suppress(Exception):
                gh.set_rejected(MoveBaseResult(), text=refused[:200])
            return
        gh.set_accepted()
        task = asyncio.create_task(self._run_move_base(gh, goal_id), name=f"move_base {goal_id}")

        def done(t: asyncio.Task[None]) -> None:
            if self._tasks.get(goal_id) is t:
                del self._tasks[goal_id]
            if t.cancelled():
                from move_base_msgs.msg import MoveBaseResult

                with contextlib.suppress(Exception):
                    gh.set_canceled(MoveBaseResult(), text="cancelled")
                self._publish_state()

        task.add_done_callback(done)
        self._tasks[goal_id] = task

    async def _run_move_base(self, gh: Any, goal_id: str) -> None:
        from move_base_msgs.msg import MoveBaseFeedback, MoveBaseResult

        def progress(_f: float) -> None:
            fields = to_move_base_feedback(*self.robot.state.base)
            gh.publish_feedback(_fill(MoveBaseFeedback(), fields))

        try:
            x, y, heading = from_move_base_goal(_msg_dict(gh.get_goal()))
            await self.robot.navigate(x, y, heading, progress)
            gh.set_succeeded(MoveBaseResult())
        except asyncio.CancelledError:
            with contextlib.suppress(Exception):
                progress(0.0)  # where the base halted (the controller reads its pose back)
            with contextlib.suppress(Exception):
                gh.set_canceled(MoveBaseResult(), text="cancelled")
        except Exception as exc:
            with contextlib.suppress(Exception):
                progress(0.0)
            with contextlib.suppress(Exception):
                gh.set_aborted(MoveBaseResult(), text=str(exc)[:200])
        finally:
            self._tasks.pop(goal_id, None)
            self._publish_state()

    def _on_cancel(self, goal_id: str) -> None:
        task = self._tasks.get(goal_id)
        if task is not None:
            task.cancel()

    def _commands(self, action: str, fields: dict[str, Any], goal_id: str) -> list[Command]:
        p = self.robot.profile
        anim = None
        if action == "play_pose_animation":
            spec = p.agent_map.get(str(fields["limb"]))
            anim = spec.animations.get(str(fields["animation"])) if spec else None
        cmds = from_goal(
            action,
            fields,
            action_id=goal_id,
            anim_duration=anim,
            nominal_pose_duration=self._nominal_pose,
        )
        return [
            Command(
                c.action_id,
                c.agent,
                c.kind,
                c.name,
                c.times,
                c.target,
                c.angle_deg,
                c.duration,
                tuple(sorted(p.subtree_resources.get(c.agent, frozenset()))),
            )
            for c in cmds
        ]

    async def _run_goal(self, action: str, gh: Any, goal_id: str) -> None:
        types = action_types(ACTION_TYPES[action])

        async def perform() -> None:
            commands = self._commands(action, _fields(gh.get_goal()), goal_id)
            duration = max((c.duration for c in commands), default=0.0)

            def progress(f: float) -> None:
                if action == "play_pose_animation":
                    gh.publish_feedback(types.feedback(elapsed_time=f * duration))
                else:
                    gh.publish_feedback(types.feedback(fraction=f))

            await asyncio.gather(*(self.robot.perform(c, progress) for c in commands))

        try:
            await _settle(gh, types, perform())
        finally:
            self._tasks.pop(goal_id, None)
            self._publish_state()

    async def _run_speech(self, gh: Any) -> None:
        types = action_types(ACTION_TYPES["sol"])
        goal_id = str(gh.get_goal_id().id)
        goal = gh.get_goal()

        def listener(event: SpeechEvent) -> None:
            gh.publish_feedback(types.feedback(**to_sol_feedback(event)))

        async def speak() -> None:
            if self.speech is None:
                raise RuntimeError("this robot was started without a speech engine")
            await self.speech.speak(from_sol_text(goal.text, goal.language or None), listener)

        try:
            await _settle(gh, types, speak())
        finally:
            self._tasks.pop(goal_id, None)

    def _publish_state(self) -> None:
        from std_msgs.msg import String

        body = {
            "owner": self.owner,
            "state": self.robot.state.to_dict(),
            "log": [
                {
                    "action_id": e.command.action_id,
                    "agent": e.command.agent,
                    "kind": e.command.kind,
                    "name": e.command.name,
                    "outcome": e.outcome,
                    "fraction": e.fraction,
                }
                for e in self.robot.log
            ],
        }
        with contextlib.suppress(Exception):
            self._state_pub.publish(String(data=json.dumps(body)))


async def _settle(gh: Any, types: Any, work: Awaitable[None]) -> None:
    """Run a goal's ``work`` and end the goal as the work ended: succeeded, preempted
    (the controller cancelled it) or aborted with the robot's message."""
    try:
        await work
        gh.set_succeeded(types.result(success=True, message=""))
    except asyncio.CancelledError:
        with contextlib.suppress(Exception):
            gh.set_canceled(types.result(success=False, message="cancelled"))
    except Exception as exc:
        with contextlib.suppress(Exception):
            gh.set_aborted(types.result(success=False, message=str(exc)), text=str(exc)[:200])


def _goal_node(goal_id: str) -> str | None:
    """The node an actionlib goal id names (``/node-3-1712.345`` → ``/node``)."""
    return goal_id.rsplit("-", 2)[0] if goal_id.count("-") >= 2 else None
