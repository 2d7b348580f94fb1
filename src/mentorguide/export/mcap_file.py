"""MCAP for Foxglove: the channels of :mod:`mentorguide.export.channels`, JSON encoded.

Schemas are registered as ``jsonschema``; the trace header goes into a ``mentorguide``
metadata record and the original JSONL trace rides along as an attachment, so the file
alone is enough to reproduce every metric.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mentorguide.export import atomic_output
from mentorguide.export.channels import SCHEMAS, ChannelMapper, ChannelMessage, schema_of
from mentorguide.export.model import Recording, RecordingBuilder, Room

__all__ = ["channel_messages", "write_mcap"]


def channel_messages(
    events: list[dict[str, Any]], room: Room, base_ns: int = 0
) -> list[ChannelMessage]:
    """Every message of the Foxglove layout for a whole trace, in log-time order."""
    builder = RecordingBuilder(room)
    mapper = ChannelMapper(room, base_ns)
    out: list[ChannelMessage] = []
    for event in events:
        changes = builder.feed(event)
        out.extend(mapper.messages(event, changes, pose=builder.pose))
    out.sort(key=lambda m: m.log_time)  # stable: a header (t 0) stays first
    return out


def write_mcap(recording: Recording, out: Path, *, base_ns: int = 0) -> Path:
    """Write ``recording`` as an MCAP file at ``out`` (atomically)."""
    from mcap.writer import Writer

    messages = channel_messages(recording.events, recording.room, base_ns)
    with atomic_output(out) as tmp, tmp.open("wb") as fh:
        writer = Writer(fh)
        writer.start(profile="", library="mentorguide")
        schema_ids: dict[str, int] = {}
        channel_ids: dict[str, int] = {}
        sequence: dict[str, int] = {}
        for m in messages:
            if m.topic not in channel_ids:
                name = schema_of(m.topic)
                if name not in schema_ids:
                    schema_ids[name] = writer.register_schema(
                        name=name, encoding="jsonschema", data=json.dumps(SCHEMAS[name]).encode()
                    )
                channel_ids[m.topic] = writer.register_channel(
                    topic=m.topic, message_encoding="json", schema_id=schema_ids[name]
                )
            seq = sequence.get(m.topic, 0)
            sequence[m.topic] = seq + 1
            writer.add_message(
                channel_id=channel_ids[m.topic],
                log_time=m.log_time,
                data=m.data(),
                publish_time=m.log_time,
                sequence=seq,
            )
        header = recording.header or {}
        writer.add_metadata(
            "mentorguide",
            {str(k): json.dumps(v) if not isinstance(v, str) else v for k, v in header.items()},
        )
        trace = "".join(json.dumps(e, ensure_ascii=False) + "\n" for e in recording.events)
        end = messages[-1].log_time if messages else base_ns
        writer.add_attachment(
            create_time=base_ns,
            log_time=end,
            name="trace.jsonl",
            media_type="application/x-ndjson",
            data=trace.encode(),
        )
        writer.finish()  # type: ignore[no-untyped-call]
    return out
