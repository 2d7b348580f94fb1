"""A ROS 2 bag (rosbag2 folder, sqlite3 storage) written with ``rosbags``: no ROS 2 needed.

Standard message types only (ROS 2 Jazzy definitions), so ``ros2 bag info/play`` and
Foxglove read it:

============================== ================================== ==========================
topic                          type                               one message per
============================== ================================== ==========================
``/mentorguide/events``        ``std_msgs/msg/String``            trace event (its JSON)
``/mentorguide/speech``        ``std_msgs/msg/String``            speech event (JSON)
``/mentorguide/agents/A``      ``std_msgs/msg/String``            state change of agent A
``/mentorguide/tour``          ``std_msgs/msg/String``            tour event (JSON)
``/mentorguide/robot_pose``    ``geometry_msgs/msg/PoseStamped``  base pose change (room)
``/tf``                        ``tf2_msgs/msg/TFMessage``         pose change (base, torso)
``/mentorguide/gaze``          ``visualization_msgs/msg/Marker``  gaze change (ARROW/DELETE)
``/mentorguide/pointing``      ``visualization_msgs/msg/Marker``  pointing change, id per arm
``/mentorguide/room``          ``visualization_msgs/msg/MarkerArray`` exhibits and listeners,
                                                                  then listeners who moved
============================== ================================== ==========================
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from mentorguide.export import atomic_output
from mentorguide.export.channels import (
    AGENTS_PREFIX,
    EVENTS,
    SPEECH,
    TOUR,
    agent_payload,
    speech_payload,
    to_ns,
)
from mentorguide.export.model import (
    TOUR_EVENTS,
    GazeSample,
    PointSample,
    PoseSample,
    Recording,
    event_time,
)

__all__ = ["GAZE", "POINTING", "ROBOT_POSE", "ROOM", "TF", "rosbag_topics", "write_rosbag2"]

ROBOT_POSE = "/mentorguide/robot_pose"
TF = "/tf"
GAZE = "/mentorguide/gaze"
POINTING = "/mentorguide/pointing"
ROOM = "/mentorguide/room"

_STRING = "std_msgs/msg/String"
_POSE = "geometry_msgs/msg/PoseStamped"
_TF = "tf2_msgs/msg/TFMessage"
_MARKER = "visualization_msgs/msg/Marker"
_MARKERS = "visualization_msgs/msg/MarkerArray"


def rosbag_topics(recording: Recording) -> dict[str, str]:
    """Every topic the bag of ``recording`` has, with its message type."""
    topics = {EVENTS: _STRING, SPEECH: _STRING}
    if any(str(e.get("event")) in TOUR_EVENTS for e in recording.events):
        topics[TOUR] = _STRING
    for s in recording.agent_samples:
        topics.setdefault(AGENTS_PREFIX + s.agent, _STRING)
    topics.update({ROBOT_POSE: _POSE, TF: _TF, ROOM: _MARKERS})
    if recording.gazes:
        topics[GAZE] = _MARKER
    if recording.pointings:
        topics[POINTING] = _MARKER
    return topics


class _Msgs:
    """Builds rosbags message objects from the Jazzy type store."""

    def __init__(self, typestore: Any) -> None:
        self.ts = typestore
        self.T = typestore.types

    def time(self, ns: int) -> Any:
        return self.T["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )

    def header(self, ns: int, frame: str = "room") -> Any:
        return self.T["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def point(self, p: tuple[float, float, float]) -> Any:
        return self.T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2])

    def quat(self, heading_deg: float) -> Any:
        h = math.radians(heading_deg) / 2.0
        return self.T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(h), w=math.cos(h))

    def pose(self, p: tuple[float, float, float], heading: float = 0.0) -> Any:
        return self.T["geometry_msgs/msg/Pose"](
            position=self.point(p), orientation=self.quat(heading)
        )

    def string(self, payload: Any) -> Any:
        return self.T[_STRING](data=json.dumps(payload, ensure_ascii=False))

    def pose_stamped(self, ns: int, s: PoseSample) -> Any:
        return self.T[_POSE](header=self.header(ns), pose=self.pose((s.x, s.y, 0.0), s.heading))

    def tf(self, ns: int, s: PoseSample) -> Any:
        """``room`` → ``base_link`` (the base pose), ``base_link`` → ``torso`` (its turn)."""
        T = self.T
        stamped = []
        for parent, child, x, y, yaw in (
            ("room", "base_link", s.x, s.y, s.heading),
            ("base_link", "torso", 0.0, 0.0, s.torso),
        ):
            transform = T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                rotation=self.quat(yaw),
            )
            stamped.append(
                T["geometry_msgs/msg/TransformStamped"](
                    header=self.header(ns, parent), child_frame_id=child, transform=transform
                )
            )
        return T[_TF](transforms=stamped)

    def marker(
        self,
        ns: int,
        space: str,
        id_: int,
        kind: int,
        *,
        points: list[tuple[float, float, float]] = (),  # type: ignore[assignment]
        at: tuple[float, float, float] = (0.0, 0.0, 0.0),
        scale: tuple[float, float, float] = (0.03, 0.08, 0.1),
        rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0),
        text: str = "",
        delete: bool = False,
    ) -> Any:
        import numpy as np

        T = self.T
        return T[_MARKER](
            header=self.header(ns),
            ns=space,
            id=id_,
            type=kind,
            action=2 if delete else 0,
            pose=self.pose(at),
            scale=T["geometry_msgs/msg/Vector3"](x=scale[0], y=scale[1], z=scale[2]),
            color=T["std_msgs/msg/ColorRGBA"](r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False,
            points=[self.point(p) for p in points],
            colors=[],
            texture_resource="",
            texture=T["sensor_msgs/msg/CompressedImage"](
                header=self.header(ns), format="", data=np.zeros(0, dtype=np.uint8)
            ),
            uv_coordinates=[],
            text=text,
            mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](
                filename="", data=np.zeros(0, dtype=np.uint8)
            ),
            mesh_use_embedded_materials=False,
        )

    def gaze(self, ns: int, g: GazeSample) -> Any:
        if g.target is None:
            return self.marker(ns, "gaze", 0, 0, delete=True)
        return self.marker(ns, "gaze", 0, 0, points=[g.origin, g.target], rgba=(0.2, 0.6, 1.0, 0.9))

    def pointing(self, ns: int, p: PointSample, id_: int) -> Any:
        if p.target is None:
            return self.marker(ns, p.arm, id_, 0, delete=True)
        return self.marker(
            ns, p.arm, id_, 0, points=[p.origin, p.target], rgba=(1.0, 0.55, 0.1, 0.95)
        )

    def room(self, ns: int, recording: Recording) -> Any:
        markers = []
        for i, (ex, p) in enumerate(recording.room.exhibits.items()):
            markers.append(
                self.marker(
                    ns, "exhibits", i, 2, at=p, scale=(0.25, 0.25, 0.25), rgba=(0.3, 0.8, 0.4, 0.9)
                )
            )
            label = recording.room.titles.get(ex, ex)
            markers.append(
                self.marker(
                    ns,
                    "exhibit_labels",
                    i,
                    9,
                    at=(p[0], p[1], p[2] + 0.35),
                    scale=(0, 0, 0.15),
                    text=label,
                )
            )
        return self.T[_MARKERS](markers=markers + self.listeners(ns, recording.room.audience))

    def listeners(self, ns: int, positions: tuple[tuple[float, float, float], ...]) -> list[Any]:
        """One sphere per listener (namespace ``audience``, id = listener index)."""
        return [
            self.marker(
                ns, "audience", i, 2, at=p, scale=(0.22, 0.22, 0.22), rgba=(0.85, 0.85, 0.85, 0.8)
            )
            for i, p in enumerate(positions)
        ]


def write_rosbag2(recording: Recording, out: Path, *, base_ns: int = 0) -> Path:
    """Write ``recording`` as a rosbag2 folder at ``out`` (replaced atomically)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    m = _Msgs(typestore)
    rows: list[tuple[int, int, str, Any]] = []  # (ns, order, topic, message)

    def add(t: float, topic: str, msg: Any) -> None:
        rows.append((to_ns(t, base_ns), len(rows), topic, msg))

    add(recording.start, ROOM, m.room(to_ns(recording.start, base_ns), recording))
    for e in recording.events:
        t = event_time(e, recording.start)
        add(t, EVENTS, m.string({"t": t, **e}))
        speech = speech_payload(e, t)
        if speech is not None:
            add(t, SPEECH, m.string(speech))
        if str(e.get("event")) in TOUR_EVENTS:
            add(t, TOUR, m.string(e))
    for s in recording.agent_samples:
        add(s.t, AGENTS_PREFIX + s.agent, m.string(agent_payload(s)))
    for p in recording.poses:
        ns = to_ns(p.t, base_ns)
        add(p.t, ROBOT_POSE, m.pose_stamped(ns, p))
        add(p.t, TF, m.tf(ns, p))
    for g in recording.gazes:
        add(g.t, GAZE, m.gaze(to_ns(g.t, base_ns), g))
    for a in recording.audiences:  # the listeners followed the robot (tours)
        add(a.t, ROOM, m.T[_MARKERS](markers=m.listeners(to_ns(a.t, base_ns), a.positions)))
    arms: dict[str, int] = {}
    for pt in recording.pointings:
        arms.setdefault(pt.arm, len(arms))
        add(pt.t, POINTING, m.pointing(to_ns(pt.t, base_ns), pt, arms[pt.arm]))
    rows.sort(key=lambda r: (r[0], r[1]))
    topics = rosbag_topics(recording)
    with atomic_output(out) as staging:
        staging.mkdir()
        bag = staging / out.name  # the bag's files are named after its folder
        with Writer(bag, version=8) as writer:
            conns = {
                topic: writer.add_connection(topic, msgtype, typestore=typestore)
                for topic, msgtype in topics.items()
            }
            for ns, _, topic, msg in rows:
                writer.write(conns[topic], ns, typestore.serialize_cdr(msg, topics[topic]))
        for item in bag.iterdir():
            item.rename(staging / item.name)
        bag.rmdir()
    return out
