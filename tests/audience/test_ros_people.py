"""People from ROS4HRI topics on the running ROS master: faces tracked, their tf frames
in the room frame, and persons' engagement; the message types match hri_msgs/tf2_msgs."""

from __future__ import annotations

import time
import uuid

from _support import ros_marks
from mentorguide.protocols import Person

pytestmark = ros_marks()


def test_generated_types_have_the_real_packages_md5_sums() -> None:
    from mentorguide.audience.ros import hri_types

    types = hri_types()
    assert types["IdsList"]._md5sum == "84a63f55b5676f78b625e8a8bb809fe5"
    assert types["EngagementLevel"]._md5sum == "98693df082bea7da40fa598b187373d9"
    assert types["TFMessage"]._md5sum == "94810edda583a504dfda3829e70d7eec"


def test_faces_positions_and_engagement_become_people(profile: object) -> None:
    import geometry_msgs.msg
    import rospy
    import std_msgs.msg

    from mentorguide.audience.ros import RosPeople, hri_types
    from mentorguide.player.session import run

    uid = uuid.uuid4().hex[:8]
    prefix, frame = f"/t{uid}/humans", f"room_{uid}"
    source = RosPeople.open(frame=frame, prefix=prefix)
    types = hri_types()
    faces = rospy.Publisher(f"{prefix}/faces/tracked", types["IdsList"], queue_size=1)
    persons = rospy.Publisher(f"{prefix}/persons/tracked", types["IdsList"], queue_size=1)
    tf = rospy.Publisher("/tf", types["TFMessage"], queue_size=10)
    face_id = rospy.Publisher(
        f"{prefix}/persons/p1/face_id", std_msgs.msg.String, queue_size=1, latch=True
    )
    engagement = rospy.Publisher(
        f"{prefix}/persons/p1/engagement_status", types["EngagementLevel"], queue_size=1
    )

    def transform(face: str, y: float) -> object:
        t = geometry_msgs.msg.TransformStamped()
        t.header.frame_id = frame
        t.child_frame_id = f"face_{face}"
        t.transform.translation.x, t.transform.translation.y = 2.0, y
        t.transform.translation.z = 1.6
        t.transform.rotation.w = 1.0
        return t

    try:
        deadline = time.monotonic() + 15
        got: list[Person] = []
        while time.monotonic() < deadline:
            faces.publish(types["IdsList"](ids=["f1", "f2"]))
            persons.publish(types["IdsList"](ids=["p1"]))
            tf.publish(types["TFMessage"](transforms=[transform("f1", 1.0), transform("f2", -1.0)]))
            face_id.publish(std_msgs.msg.String(data="f2"))
            engagement.publish(types["EngagementLevel"](level=1))  # DISENGAGED
            got = source.people(0.0)
            if len(got) == 2 and not next(p for p in got if p.id == "f2").engaged:
                break
            time.sleep(0.2)
        by_id = {p.id: p for p in source.people(0.0)}
        assert set(by_id) == {"f1", "f2"}
        assert by_id["f1"].head == (2.0, 1.0, 1.6) and by_id["f1"].engaged
        assert not by_id["f2"].engaged  # its person is disengaged
        # eye contact goes to the engaged face only
        result = run("We look around. " * 6, people=source)
        looks = {
            e["person"]
            for e in result.events
            if e["event"] == "start" and e.get("action") == "look:listener"
        }
        assert looks == {"f1"}
        # a face that is no longer tracked is not a person any more
        for _ in range(25):
            faces.publish(types["IdsList"](ids=["f2"]))
            if {p.id for p in source.people(0.0)} == {"f2"}:
                break
            time.sleep(0.2)
        assert {p.id for p in source.people(0.0)} == {"f2"}
    finally:
        source.close()
        for pub in (faces, persons, tf, face_id, engagement):
            pub.unregister()
