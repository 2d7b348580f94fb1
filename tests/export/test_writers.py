"""Each export read back with an independent reader and compared with the trace."""

from __future__ import annotations

import csv
import itertools
import json
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings

from mentorguide.export import export_trace
from mentorguide.export.model import build_recording, room_from_tour
from mentorguide.tour import Tour
from mentorguide.trace import timed

from .test_model import lifecycles

Events = list[dict[str, Any]]
NS = 1_000_000_000
EXTRA = "needs the export extra: pip install -e '.[export]'"


def _needs(module: str) -> None:
    pytest.importorskip(module, reason=EXTRA)


TRACES = ["mentor1_robot", "conflicts", "baseline"]


def _started(events: Events) -> list[dict[str, Any]]:
    return [e for e in events if e["event"] == "start"]


def _agent_events(events: Events) -> Counter[str]:
    """Per agent: start, progress and terminal events of actions that started."""
    counts: Counter[str] = Counter()
    scope, running = 0, set()
    for e in events:
        if e["event"] == "done":
            scope += 1
        key = (scope, e.get("action_id"))
        if e["event"] == "start":
            running.add(key)
        if key in running and e["event"] in ("start", "progress", "complete", "cancel", "fail"):
            counts[e["agent"]] += 1
            if e["event"] in ("complete", "cancel", "fail"):
                running.discard(key)
    return counts


# ------------------------------------------------------------------ MCAP


def _read_mcap(
    path: Path,
) -> tuple[dict[str, list[tuple[int, dict[str, Any]]]], dict[str, str], Any]:
    from mcap.reader import make_reader

    by_topic: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    schemas: dict[str, str] = {}
    with path.open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            schemas[channel.topic] = schema.name
            by_topic.setdefault(channel.topic, []).append(
                (message.log_time, json.loads(message.data))
            )
        summary = reader.get_summary()
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    return by_topic, schemas, (summary, meta, attachments)


@pytest.mark.parametrize("name", TRACES)
def test_mcap_reads_back_with_the_mcap_reader(
    name: str, scenario_traces: dict[str, Events], tour: Tour, tmp_path: Path
) -> None:
    _needs("mcap")
    events = scenario_traces[name]
    out = export_trace(events, tmp_path / "run.mcap", tour=tour)
    topics, schemas, (summary, meta, attachments) = _read_mcap(out)
    # every trace event once, at its trace time
    logged = topics["/mentorguide/events"]
    assert len(logged) == len(events)
    assert [p for _, p in logged] == [{"t": e.get("t", 0.0), **e} for e in events]
    assert [ns for ns, _ in logged] == [round(e.get("t", 0.0) * NS) for e in events]
    speech = [e for e in events if e["event"].startswith("speech_")]
    assert len(topics["/mentorguide/speech"]) == len(speech)
    assert [p["text"] for _, p in topics["/mentorguide/speech"] if p["kind"] == "word"] == [
        e["text"] for e in speech if e.get("mark") == "word"
    ]
    # one channel per agent: its action's start, progress and end
    for agent, count in _agent_events(events).items():
        assert len(topics[f"/mentorguide/agents/{agent}"]) == count, agent
        assert schemas[f"/mentorguide/agents/{agent}"] == "mentorguide.AgentState"
    rec = build_recording(events, room_from_tour(tour))
    assert len(topics["/tf"]) == 2 * len(rec.poses)  # room → base_link, base_link → torso
    assert schemas["/tf"] == "foxglove.FrameTransform"
    assert schemas["/mentorguide/scene"] == "foxglove.SceneUpdate"
    assert schemas["/mentorguide/log"] == "foxglove.Log"
    assert summary.statistics.message_count == sum(len(v) for v in topics.values())
    assert meta["mentorguide"] == (
        {k: v if isinstance(v, str) else json.dumps(v) for k, v in events[0].items()}
        if events[0]["event"] == "header"
        else {}
    )
    assert [json.loads(line) for line in attachments["trace.jsonl"].decode().splitlines()] == events


def test_mcap_3d_scene_shows_turning_looking_and_pointing(
    scenario_traces: dict[str, Events], tour: Tour, tmp_path: Path
) -> None:
    _needs("mcap")
    events = scenario_traces["conflicts"]
    topics, _, _ = _read_mcap(export_trace(events, tmp_path / "run.mcap", tour=tour))
    exhibit = tour.exhibit("mentor1_robot")
    assert exhibit is not None
    scene = [p for _, p in topics["/mentorguide/scene"]]
    ids = {e["id"] for p in scene for e in p["entities"]}
    assert {"robot", "audience", "gaze", "exhibit/mentor1_robot"} <= ids
    pointing = [e for p in scene for e in p["entities"] if e["id"].startswith("point/")]
    assert pointing
    end = pointing[0]["lines"][0]["points"][1]
    assert (end["x"], end["y"], end["z"]) == exhibit.position
    # the robot turned: the torso's yaw changed over time
    yaws = {
        round(p["rotation"]["z"], 6) for _, p in topics["/tf"] if p["child_frame_id"] == "torso"
    }
    assert len(yaws) > 1
    robot = next(e for p in scene for e in p["entities"] if e["id"] == "robot")
    assert robot["frame_id"] == "torso" and robot["frame_locked"]
    frames = {(p["parent_frame_id"], p["child_frame_id"]) for _, p in topics["/tf"]}
    assert frames == {("room", "base_link"), ("base_link", "torso")}


def test_mcap_log_times_follow_a_wall_clock_start(
    scenario_traces: dict[str, Events], tour: Tour, tmp_path: Path
) -> None:
    _needs("mcap")
    events = scenario_traces["mentor1_robot"]
    out = export_trace(events, tmp_path / "run.mcap", tour=tour, start="2026-05-04T10:00:00Z")
    topics, _, _ = _read_mcap(out)
    base = 1777888800 * NS
    assert topics["/mentorguide/events"][0][0] == base + round(timed(events)[0]["t"] * NS)
    assert topics["/mentorguide/events"][-1][0] == base + round(events[-1]["t"] * NS)


# ------------------------------------------------------------------ rosbag2


@pytest.mark.parametrize("name", TRACES)
def test_rosbag2_reads_back_with_rosbags(
    name: str, scenario_traces: dict[str, Events], tour: Tour, tmp_path: Path
) -> None:
    _needs("rosbags")
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    events = scenario_traces[name]
    out = export_trace(events, tmp_path / "bag", tour=tour)
    ts = get_typestore(Stores.ROS2_JAZZY)
    msgs: dict[str, list[tuple[int, Any]]] = {}
    with Reader(out) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append((stamp, ts.deserialize_cdr(raw, conn.msgtype)))
    assert types["/mentorguide/events"] == "std_msgs/msg/String"
    assert types["/mentorguide/robot_pose"] == "geometry_msgs/msg/PoseStamped"
    assert [json.loads(m.data) for _, m in msgs["/mentorguide/events"]] == [
        {"t": e.get("t", 0.0), **e} for e in events
    ]
    assert [s for s, _ in msgs["/mentorguide/events"]] == [
        round(e.get("t", 0.0) * NS) for e in events
    ]
    for agent, count in _agent_events(events).items():
        assert len(msgs[f"/mentorguide/agents/{agent}"]) == count
    rec = build_recording(events, room_from_tour(tour))
    poses = msgs["/mentorguide/robot_pose"]
    assert len(poses) == len(rec.poses) == len(msgs["/tf"])
    assert all(len(m.transforms) == 2 for _, m in msgs["/tf"])
    for (stamp, msg), sample in zip(poses, rec.poses, strict=True):
        assert stamp == round(sample.t * NS)
        assert msg.header.stamp.sec * NS + msg.header.stamp.nanosec == stamp
        assert (msg.pose.position.x, msg.pose.position.y) == (sample.x, sample.y)
    if rec.gazes:
        assert types["/mentorguide/gaze"] == "visualization_msgs/msg/Marker"
        gazes = msgs["/mentorguide/gaze"]
        assert len(gazes) == len(rec.gazes)
        for (_, m), g in zip(gazes, rec.gazes, strict=True):
            if g.target is None:
                assert m.action == 2
            else:
                assert (m.points[1].x, m.points[1].y, m.points[1].z) == g.target
    if rec.pointings:
        assert len(msgs["/mentorguide/pointing"]) == len(rec.pointings)
    assert len(msgs["/mentorguide/room"]) == 1


# ------------------------------------------------------------------ ELAN


def _agent_tier_annotations(eaf: Any, agent: str) -> list[tuple[int, int, str]]:
    rows = []
    for tier in eaf.get_tier_names():
        if tier == agent or (tier.startswith(agent + " #") and not tier.endswith("outcome")):
            rows.extend(eaf.get_annotation_data_for_tier(tier))
    return sorted((a, b, v) for a, b, v, *_ in rows)


@pytest.mark.parametrize("name", TRACES)
def test_eaf_reads_back_with_pympi(
    name: str, scenario_traces: dict[str, Events], tour: Tour, tmp_path: Path
) -> None:
    import pympi

    events = scenario_traces[name]
    out = export_trace(events, tmp_path / "run.eaf", tour=tour)
    eaf = pympi.Elan.Eaf(str(out))
    words = [e for e in events if e.get("mark") == "word"]
    assert [v for _, _, v in sorted(eaf.get_annotation_data_for_tier("words"))] == [
        w["text"] for w in words
    ]
    assert [a for a, _, _ in sorted(eaf.get_annotation_data_for_tier("words"))] == [
        round(w["t"] * 1000) for w in words
    ]
    # every executed action exactly once on its agent's tier, with its bounds in ms
    expected: dict[str, list[tuple[int, int, str]]] = {}
    for i in build_recording(events).intervals:
        a = round(i.start * 1000)
        b = max(round(i.end * 1000), a + 1)
        label = i.action + ("" if i.source == "scenario" else f" ({i.source})")
        expected.setdefault(i.agent, []).append((a, b, label))
    for agent, rows in expected.items():
        assert _agent_tier_annotations(eaf, agent) == sorted(rows), agent
    ignored = sum(e["event"] == "ignore" for e in events)
    tiers = eaf.get_tier_names()
    got_ignored = sum(
        len(eaf.get_annotation_data_for_tier(t)) for t in tiers if t.split(" #")[0] == "ignored"
    )
    assert got_ignored == ignored
    # outcomes hang under their action (symbolic association)
    outcome = next(t for t in tiers if t.endswith(" outcome"))
    assert eaf.get_parameters_for_tier(outcome)["PARENT_REF"] == outcome.removesuffix(" outcome")


def test_eaf_is_eaf_3_and_overlaps_go_to_lanes(
    scenario_traces: dict[str, Events], tour: Tour, tmp_path: Path
) -> None:
    out = export_trace(scenario_traces["conflicts"], tmp_path / "run.eaf", tour=tour)
    root = ET.parse(out).getroot()
    assert (root.get("FORMAT"), root.get("VERSION")) == ("3.0", "3.0")
    assert root.find("HEADER").get("TIME_UNITS") == "milliseconds"  # type: ignore[union-attr]
    slots = {s.get("TIME_SLOT_ID"): int(s.get("TIME_VALUE", "-1")) for s in root.iter("TIME_SLOT")}
    for tier in root.iter("TIER"):
        spans = sorted(
            (slots[a.get("TIME_SLOT_REF1")], slots[a.get("TIME_SLOT_REF2")])
            for a in tier.iter("ALIGNABLE_ANNOTATION")
        )
        for (_a1, b1), (a2, _) in itertools.pairwise(spans):
            assert b1 <= a2, f"overlap on tier {tier.get('TIER_ID')}"
        assert all(a < b for a, b in spans)


def test_eaf_links_media(scenario_traces: dict[str, Events], tmp_path: Path) -> None:
    import pympi

    video = tmp_path / "session.mp4"
    video.write_bytes(b"")
    out = export_trace(scenario_traces["soft_gripper"], tmp_path / "run.eaf", media=video)
    eaf = pympi.Elan.Eaf(str(out))
    assert eaf.media_descriptors[0]["RELATIVE_MEDIA_URL"] == "./session.mp4"
    assert eaf.media_descriptors[0]["MIME_TYPE"] == "video/mp4"


# ------------------------------------------------------------------ CSV


@pytest.mark.parametrize("name", TRACES)
def test_csv_has_one_row_per_executed_action(
    name: str, scenario_traces: dict[str, Events], tmp_path: Path
) -> None:
    events = scenario_traces[name]
    out = export_trace(events, tmp_path / "run.csv")
    with out.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0])[:7] == ["agent", "action", "source", "priority", "start", "end", "outcome"]
    starts = _started(events)
    assert len(rows) == len(starts)
    ends = {}
    for e in events:
        if e["event"] in ("complete", "cancel", "fail"):
            ends.setdefault(e["action_id"], e)
    got = sorted((r["action_id"], float(r["start"]), float(r["end"]), r["outcome"]) for r in rows)
    want = sorted(
        (s["action_id"], s["t"], ends[s["action_id"]]["t"], ends[s["action_id"]]["event"])
        for s in starts
    )
    assert got == want


# ------------------------------------------------------------------ tours


def test_a_tour_trace_exports_its_exhibits_and_navigation(
    tour_events: Events, tour: Tour, tmp_path: Path
) -> None:
    import pympi

    eaf = pympi.Elan.Eaf(str(export_trace(tour_events, tmp_path / "tour.eaf", tour=tour)))
    exhibits = sorted(eaf.get_annotation_data_for_tier("exhibits"))
    assert [v for _, _, v in exhibits] == [
        "MENTOR-1, the robot guide: presented",
        "Soft pneumatic gripper: presented",
        "nowhere: skipped",
    ]
    navigation = sorted(eaf.get_annotation_data_for_tier("navigation"))
    assert [v for _, _, v in navigation] == [
        "mentor1_robot: done",
        "soft_gripper: done",
        "nowhere: fail (blocked)",
    ]
    assert navigation[0][:2] == (0, 2000)

    with (export_trace(tour_events, tmp_path / "tour.csv")).open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == sum(e["event"] == "start" for e in tour_events)
    assert {r["exhibit"] for r in rows} == {"mentor1_robot", "soft_gripper"}


def test_a_tour_trace_exports_to_mcap_and_rosbag2(
    tour_events: Events, tour: Tour, tmp_path: Path
) -> None:
    _needs("mcap")
    _needs("rosbags")
    topics, _, _ = _read_mcap(export_trace(tour_events, tmp_path / "tour.mcap", tour=tour))
    tour_kinds = [p["event"] for _, p in topics["/mentorguide/tour"]]
    assert tour_kinds == [
        e["event"]
        for e in tour_events
        if e["event"]
        in {
            "tour_start",
            "nav_start",
            "nav_progress",
            "nav_done",
            "nav_fail",
            "exhibit_start",
            "exhibit_done",
            "tour_done",
        }
    ]
    # the base drove to each stand
    final = [p for _, p in topics["/tf"] if p["child_frame_id"] == "base_link"]
    xs = {round(p["translation"]["x"], 6) for p in final}
    assert {1.0, 2.0} <= xs

    from rosbags.rosbag2 import Reader

    with Reader(export_trace(tour_events, tmp_path / "tourbag", tour=tour)) as reader:
        counts = Counter(c.topic for c, _, _ in reader.messages())
    assert counts["/mentorguide/tour"] == len(tour_kinds)
    assert counts["/mentorguide/events"] == len(tour_events)


def _undeclared(message: Any, schema: dict[str, Any], where: str = "") -> list[str]:
    """Keys of ``message`` that its schema does not declare (Foxglove ignores them)."""
    out = []
    if isinstance(message, dict) and "properties" in schema:
        for key, value in message.items():
            if key not in schema["properties"]:
                if not schema.get("additionalProperties"):
                    out.append(f"{where}.{key}")
                continue
            out.extend(_undeclared(value, schema["properties"][key], f"{where}.{key}"))
    elif isinstance(message, list) and "items" in schema:
        for item in message:
            out.extend(_undeclared(item, schema["items"], f"{where}[]"))
    return out


def test_every_mcap_message_matches_its_channel_schema(
    scenario_traces: dict[str, Events], tour_events: Events, tour: Tour, tmp_path: Path
) -> None:
    _needs("mcap")
    jsonschema = pytest.importorskip("jsonschema")
    from mentorguide.export.channels import SCHEMAS

    for name, events in (("conflicts", scenario_traces["conflicts"]), ("tour", tour_events)):
        topics, schemas, _ = _read_mcap(export_trace(events, tmp_path / f"{name}.mcap", tour=tour))
        for topic, messages in topics.items():
            schema = SCHEMAS[schemas[topic]]
            validator = jsonschema.Draft202012Validator(schema)
            for _, payload in messages:
                validator.validate(payload)
                assert not _undeclared(payload, schema), (topic, _undeclared(payload, schema))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(events=lifecycles())
def test_eaf_and_csv_hold_every_interval_of_random_traces(events: Events, tmp_path: Path) -> None:
    """Random action lives (overlapping on one agent too): every interval exactly once,
    overlaps moved to extra lanes, bounds in ms."""
    import pympi

    eaf = pympi.Elan.Eaf(str(export_trace(events, tmp_path / "r.eaf")))
    rec = build_recording(events)
    for agent in {i.agent for i in rec.intervals}:
        want = sorted(
            (round(i.start * 1000), max(round(i.end * 1000), round(i.start * 1000) + 1), i.action)
            for i in rec.intervals
            if i.agent == agent
        )
        assert _agent_tier_annotations(eaf, agent) == want
    with export_trace(events, tmp_path / "r.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == sum(e["event"] == "start" for e in events)


def test_eaf_has_questions_and_answers(tmp_path: Path) -> None:
    import pympi

    events: Events = [
        {"t": 1.0, "event": "question", "text": "How heavy is it?", "person": 2},
        {"t": 3.5, "event": "answer", "text": "About two kilos.", "source": "offline"},
    ]
    eaf = pympi.Elan.Eaf(str(export_trace(events, tmp_path / "q.eaf")))
    assert eaf.get_annotation_data_for_tier("questions") == [
        (1000, 3500, "2: How heavy is it?: answered")
    ]
    assert eaf.get_annotation_data_for_tier("answers") == [(3500, 3800, "About two kilos.")]
