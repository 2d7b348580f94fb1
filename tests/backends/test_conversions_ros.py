"""ROS goal conversions: Command → goal fields → Command round trip, and /sol SSML."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mentorguide.backends.conversions.ros import (
    ACTION_OF_KIND,
    from_goal,
    from_sol_feedback,
    from_sol_text,
    progress_from_feedback,
    to_goal,
    to_sol_feedback,
    to_sol_text,
)
from mentorguide.errors import BackendError
from mentorguide.protocols import Command, SpeechEvent, SpeechMark, Utterance

_num = st.floats(-50, 50, allow_nan=False)
_dur = st.floats(0.05, 20)
_name = st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12)

commands = st.one_of(
    st.builds(
        Command,
        _name,
        st.sampled_from(["right_arm", "head"]),
        st.just("pose"),
        _name,
        duration=_dur,
    ),
    st.builds(
        Command,
        _name,
        st.just("head"),
        st.just("anim"),
        _name,
        times=st.integers(1, 5),
        duration=st.just(1.2),
    ),
    st.builds(Command, _name, st.just("emotion"), st.just("facial"), _name, duration=_dur),
    st.builds(Command, _name, st.just("brows"), st.just("brows"), _name, duration=_dur),
    st.builds(Command, _name, st.just("eyes"), st.just("eyes"), _name, duration=_dur),
    st.builds(
        Command,
        _name,
        st.just("head"),
        st.just("look"),
        target=st.tuples(_num, _num, _num),
        duration=_dur,
    ),
    st.builds(
        Command,
        _name,
        st.just("left_arm"),
        st.just("point"),
        target=st.tuples(_num, _num, _num),
        duration=_dur,
    ),
    st.builds(Command, _name, st.just("carriage"), st.just("turn"), angle_deg=_num, duration=_dur),
)


@settings(max_examples=300, deadline=None)
@given(commands)
def test_goal_round_trip(command: Command) -> None:
    action, fields = to_goal(command, nominal_pose_duration=1.0)
    assert action == ACTION_OF_KIND[command.kind]
    per_rep = command.duration / command.times if command.kind == "anim" else None
    (back,) = from_goal(action, fields, action_id=command.action_id, anim_duration=per_rep)
    assert back.kind == command.kind and back.agent == command.agent
    assert back.name == command.name and back.times == command.times
    assert back.target == command.target and back.angle_deg == command.angle_deg
    assert back.duration == pytest.approx(command.duration)


def test_pose_on_several_limbs_gives_one_command_each() -> None:
    cmds = from_goal(
        "move_limbs_to_pose",
        {"limbs": ["right_arm", "left_arm"], "poses": ["raised", "neutral"], "speed": 2.0},
        action_id="g",
    )
    assert [(c.agent, c.name, c.duration) for c in cmds] == [
        ("right_arm", "raised", 0.5),
        ("left_arm", "neutral", 0.5),
    ]
    with pytest.raises(BackendError, match="same length"):
        from_goal("move_limbs_to_pose", {"limbs": ["a"], "poses": [], "speed": 1.0}, action_id="g")


def test_animation_progress_from_elapsed_time() -> None:
    assert progress_from_feedback("play_pose_animation", {"elapsed_time": 1.0}, 4.0) == 0.25
    assert progress_from_feedback("look_at", {"fraction": 0.5}, 4.0) == 0.5


utterances = st.builds(
    Utterance,
    text=st.text(alphabet=st.characters(blacklist_categories=["Cs", "Cc"]), max_size=40),
    language=st.sampled_from(["en", "ru"]),
)


@settings(max_examples=200, deadline=None)
@given(utterances, st.data())
def test_sol_text_round_trip(utterance: Utterance, data: st.DataObject) -> None:
    n = len(utterance.text)
    offsets = data.draw(st.lists(st.integers(0, n), max_size=4))
    marks = tuple(SpeechMark(f"t{i}", o) for i, o in enumerate(sorted(offsets)))
    pauses = tuple(
        sorted(
            data.draw(
                st.lists(
                    st.tuples(st.integers(0, n), st.sampled_from([0.5, 1.0, 2.25])), max_size=2
                )
            )
        )
    )
    u = Utterance(utterance.text, utterance.language, marks, pauses)
    assert from_sol_text(to_sol_text(u)) == u


def test_sol_text_is_ssml_with_marks() -> None:
    u = Utterance("Look <here> & there", marks=(SpeechMark("t0", 5),), pauses=((11, 1.5),))
    assert to_sol_text(u) == (
        '<speak xml:lang="en">Look <mark name="t0"/>&lt;here&gt;<break time="1.5s"/> &amp; there</speak>'
    )


@settings(deadline=None)
@given(
    st.builds(
        SpeechEvent,
        st.sampled_from(["start", "mark", "word", "end"]),
        st.just(0.0),
        st.none() | _name,
        st.none() | st.integers(0, 99),
        st.none() | st.integers(0, 99),
    )
)
def test_sol_feedback_round_trip(event: SpeechEvent) -> None:
    assert from_sol_feedback(to_sol_feedback(event)) == event


# --------------------------------------------------------------------------- move_base


@given(
    st.floats(-100, 100, allow_nan=False),
    st.floats(-100, 100, allow_nan=False),
    st.floats(-179.9, 180.0, allow_nan=False),
)
def test_move_base_goal_round_trip(x: float, y: float, heading: float) -> None:
    from mentorguide.backends.conversions.ros import (
        from_move_base_feedback,
        from_move_base_goal,
        to_move_base_feedback,
        to_move_base_goal,
    )

    goal = to_move_base_goal(x, y, heading)
    assert goal["target_pose"]["header"]["frame_id"] == "map"
    gx, gy, gh = from_move_base_goal(goal)
    assert (gx, gy) == (x, y) and gh == pytest.approx(heading, abs=1e-9)
    fx, fy, fh = from_move_base_feedback(to_move_base_feedback(x, y, heading))
    assert (fx, fy) == (x, y) and fh == pytest.approx(heading, abs=1e-9)


def test_yaw_quaternion_pairs() -> None:
    from mentorguide.backends.conversions.ros import quaternion_to_yaw, yaw_to_quaternion

    assert yaw_to_quaternion(0.0) == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    assert quaternion_to_yaw(yaw_to_quaternion(90.0)) == pytest.approx(90.0)
    assert quaternion_to_yaw(yaw_to_quaternion(180.0)) == pytest.approx(180.0)
    assert quaternion_to_yaw(yaw_to_quaternion(-180.0)) == pytest.approx(180.0)


def test_a_bad_move_base_goal_is_named() -> None:
    from mentorguide.backends.conversions.ros import from_move_base_goal
    from mentorguide.errors import BackendError

    with pytest.raises(BackendError, match="move_base goal"):
        from_move_base_goal({"target_pose": {"pose": {}}})
