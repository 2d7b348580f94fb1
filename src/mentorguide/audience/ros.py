"""The live audience from ROS 1, following the ROS4HRI conventions (REP 155) where feasible.

What is read:

* ``/humans/faces/tracked`` (``hri_msgs/IdsList``): the ids of the faces tracked now. A
  face that is not listed is not tracked (not looked at).
* ``/tf`` (``tf2_msgs/TFMessage``): a face's head position is the translation of the
  transform whose ``child_frame_id`` is ``face_<id>`` and whose ``header.frame_id`` is
  the room frame (``map`` by default, ``frame=``). Chains of transforms are **not**
  composed (no tf2 buffer: Debian's ROS has no ``tf2_ros`` for Python here): the face
  frames must be published relative to the room frame.
* ``/humans/persons/tracked`` (``hri_msgs/IdsList``), ``/humans/persons/<id>/face_id``
  (``std_msgs/String``) and ``/humans/persons/<id>/engagement_status``
  (``hri_msgs/EngagementLevel``): a face whose person is ``ENGAGING`` or ``ENGAGED`` is
  engaged; ``DISENGAGED``/``DISENGAGING`` is not; a face with no person or no status yet
  counts as engaged (a tracker without engagement estimation still gets eye contact).

Not covered: bodies and voices (``/humans/bodies``, ``/humans/voices``), the face's
``roi``/``cropped``/``aligned`` images, ``gaze_<id>`` frames, anonymous persons, and tf
lookups through intermediate frames. The message classes are generated at run time
(``genpy``) from the ROS4HRI definitions, so ``hri_msgs`` need not be installed; their
md5 sums equal the real packages' (checked in the tests).
"""

from __future__ import annotations

import threading
from functools import cache
from typing import Any

from mentorguide.protocols import Person

__all__ = [
    "ENGAGEMENT_LEVEL",
    "IDS_LIST",
    "TF_MESSAGE",
    "RosPeople",
    "hri_types",
]

IDS_LIST = "std_msgs/Header header\nstring[] ids\n"
"""``hri_msgs/IdsList``."""

ENGAGEMENT_LEVEL = (
    "std_msgs/Header header\nuint8 UNKNOWN=0\nuint8 DISENGAGED=1\nuint8 ENGAGING=2\n"
    "uint8 ENGAGED=3\nuint8 DISENGAGING=4\nuint8 level\n"
)
"""``hri_msgs/EngagementLevel``."""

TF_MESSAGE = "geometry_msgs/TransformStamped[] transforms\n"
"""``tf2_msgs/TFMessage``."""

_SEP = "\n" + "=" * 80 + "\n"
_ENGAGED_LEVELS = frozenset({2, 3})
_DISENGAGED_LEVELS = frozenset({1, 4})


def _core(full_text: str) -> str:
    return str(full_text).split(_SEP)[0]


@cache
def hri_types() -> dict[str, Any]:
    """``{"IdsList", "EngagementLevel", "TFMessage"}`` message classes (generated once)."""
    import genpy.dynamic
    import geometry_msgs.msg
    import std_msgs.msg

    header = _core(std_msgs.msg.Header._full_text)
    out: dict[str, Any] = {}
    for name, text in (("IdsList", IDS_LIST), ("EngagementLevel", ENGAGEMENT_LEVEL)):
        full = f"{text}{_SEP}MSG: std_msgs/Header\n{header}"
        out[name] = genpy.dynamic.generate_dynamic(f"hri_msgs/{name}", full)[f"hri_msgs/{name}"]
    deps = {
        "geometry_msgs/TransformStamped": geometry_msgs.msg.TransformStamped,
        "std_msgs/Header": std_msgs.msg.Header,
        "geometry_msgs/Transform": geometry_msgs.msg.Transform,
        "geometry_msgs/Vector3": geometry_msgs.msg.Vector3,
        "geometry_msgs/Quaternion": geometry_msgs.msg.Quaternion,
    }
    full = TF_MESSAGE + "".join(
        f"{_SEP}MSG: {n}\n{_core(cls._full_text)}" for n, cls in deps.items()
    )
    out["TFMessage"] = genpy.dynamic.generate_dynamic("tf2_msgs/TFMessage", full)[
        "tf2_msgs/TFMessage"
    ]
    return out


class RosPeople:
    """A :class:`~mentorguide.protocols.PeopleSource` from ROS4HRI topics (see the module
    docstring). ``RosPeople.open()`` initialises this process's rospy node if needed and
    subscribes; :meth:`close` unsubscribes. Callbacks arrive on rospy's threads; the state
    is guarded by a lock and :meth:`people` never blocks on the network."""

    def __init__(self, *, frame: str = "map", prefix: str = "/humans") -> None:
        self.frame = frame
        self.prefix = prefix.rstrip("/")
        self._lock = threading.Lock()
        self._faces: tuple[str, ...] = ()
        self._heads: dict[str, tuple[float, float, float]] = {}
        self._face_of: dict[str, str] = {}  # person id -> face id
        self._level: dict[str, int] = {}  # person id -> engagement level
        self._subs: list[Any] = []
        self._person_subs: dict[str, list[Any]] = {}

    @classmethod
    def open(cls, *, frame: str = "map", prefix: str = "/humans") -> RosPeople:
        from mentorguide.backends.ros import check_master, ensure_node, import_rospy

        check_master()
        ensure_node("mentorguide_people")
        rospy = import_rospy()
        self = cls(frame=frame, prefix=prefix)
        types = hri_types()
        self._subs = [
            rospy.Subscriber(f"{self.prefix}/faces/tracked", types["IdsList"], self._on_faces),
            rospy.Subscriber("/tf", types["TFMessage"], self._on_tf),
            rospy.Subscriber(f"{self.prefix}/persons/tracked", types["IdsList"], self._on_persons),
        ]
        return self

    # ------------------------------------------------------------------ callbacks

    def _on_faces(self, msg: Any) -> None:
        with self._lock:
            self._faces = tuple(str(i) for i in msg.ids)

    def _on_tf(self, msg: Any) -> None:
        with self._lock:
            for tr in msg.transforms:
                child = str(tr.child_frame_id).lstrip("/")
                if not child.startswith("face_"):
                    continue
                if str(tr.header.frame_id).lstrip("/") != self.frame:
                    continue
                v = tr.transform.translation
                self._heads[child[len("face_") :]] = (float(v.x), float(v.y), float(v.z))

    def _on_persons(self, msg: Any) -> None:
        from mentorguide.backends.ros import import_rospy

        rospy = import_rospy()
        import std_msgs.msg

        ids = {str(i) for i in msg.ids}
        with self._lock:
            new = sorted(ids - set(self._person_subs))
            gone = sorted(set(self._person_subs) - ids)
        for pid in gone:
            for sub in self._person_subs.pop(pid, []):
                sub.unregister()
            with self._lock:
                self._face_of.pop(pid, None)
                self._level.pop(pid, None)
        types = hri_types()
        for pid in new:
            base = f"{self.prefix}/persons/{pid}"
            self._person_subs[pid] = [
                rospy.Subscriber(
                    f"{base}/face_id", std_msgs.msg.String, self._on_face_id, callback_args=pid
                ),
                rospy.Subscriber(
                    f"{base}/engagement_status",
                    types["EngagementLevel"],
                    self._on_engagement,
                    callback_args=pid,
                ),
            ]

    def _on_face_id(self, msg: Any, pid: str) -> None:
        with self._lock:
            self._face_of[pid] = str(msg.data)

    def _on_engagement(self, msg: Any, pid: str) -> None:
        with self._lock:
            self._level[pid] = int(msg.level)

    # ------------------------------------------------------------------ source

    def people(self, t: float) -> list[Person]:
        """The tracked faces that have a position in the room frame."""
        with self._lock:
            level_of_face = {
                face: self._level[pid] for pid, face in self._face_of.items() if pid in self._level
            }
            out = []
            for face in self._faces:
                head = self._heads.get(face)
                if head is None:
                    continue
                level = level_of_face.get(face)
                engaged = level not in _DISENGAGED_LEVELS
                out.append(Person(face, head, engaged))
            return out

    def close(self) -> None:
        for sub in self._subs:
            sub.unregister()
        for subs in self._person_subs.values():
            for sub in subs:
                sub.unregister()
        self._subs, self._person_subs = [], {}
